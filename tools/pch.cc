// Compiles the shared precompiled header once (see tools/pch.h).

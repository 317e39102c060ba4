// The contact env family (Bullet rigid bodies): Transport, ReverseTransport and Wheel, each the
// batched engine (contact_vec_env.h) over one task class per env instance.
#pragma once

#include "envs/contact/contact_config.h"
#include "envs/contact/reverse_transport.h"
#include "envs/contact/transport.h"
#include "envs/contact/wheel.h"

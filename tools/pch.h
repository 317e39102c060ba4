// Precompiled header shared by every smarl target: LibTorch alone costs ~20 s per translation unit.
#pragma once
#include <torch/torch.h>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

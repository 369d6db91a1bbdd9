// Precompiled header shared by every target (see cmake/funphase.cmake).
// Only stable, heavy third-party headers belong here.
#pragma once
#include <torch/torch.h>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>
#include <map>
#include <memory>
#include <optional>
#include <filesystem>

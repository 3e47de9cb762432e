#pragma once

/// @file
/// @brief The evmocap version, as macros and as constexpr values.

#define EVMOCAP_VERSION_MAJOR 0
#define EVMOCAP_VERSION_MINOR 1
#define EVMOCAP_VERSION_PATCH 0
#define EVMOCAP_VERSION_STRING "0.1.0"

namespace evmocap {
inline constexpr int kVersionMajor = EVMOCAP_VERSION_MAJOR;
inline constexpr int kVersionMinor = EVMOCAP_VERSION_MINOR;
inline constexpr int kVersionPatch = EVMOCAP_VERSION_PATCH;
inline constexpr const char* kVersionString = EVMOCAP_VERSION_STRING;
}  // namespace evmocap

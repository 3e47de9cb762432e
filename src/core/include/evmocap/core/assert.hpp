#pragma once

/// @file
/// @brief EVMOCAP_ASSERT: an invariant check that compiles out in release builds.

#include <cassert>

#ifdef NDEBUG
#define EVMOCAP_ASSERT(condition) static_cast<void>(0)
#else
#define EVMOCAP_ASSERT(condition) assert(condition)
#endif

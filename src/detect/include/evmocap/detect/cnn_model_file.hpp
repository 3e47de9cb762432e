#pragma once

/// @file
/// The CNN detector's model file: a first line `evmocap-cnn-detector`, a second line of JSON
/// (the format version, the network's shape and what it was trained for and on), then the
/// weights as a libtorch archive. The first two lines are read without libtorch, so that a file
/// that is not a model, a model of another format version or one trained for another sensor
/// size fails with a clear error before any weights are read.

#include <cstdint>
#include <evmocap/core/event.hpp>
#include <string>
#include <string_view>

namespace evmocap::detect {

inline constexpr std::string_view kCnnModelMagic = "evmocap-cnn-detector";
inline constexpr int kCnnModelFormatVersion = 1;

struct CnnModelHeader {
  int format_version{kCnnModelFormatVersion};
  std::string architecture{"centre-net-lite"};
  SensorGeometry sensor{};        ///< the sensor size the model takes
  int downscale{4};               ///< input cell = downscale x downscale pixels
  std::int64_t window_us{20000};  ///< the window it was trained on
  int input_channels{4};
  int width{24};                    ///< channels of its first layer (the others are multiples)
  double size_scale_px{32.0};       ///< box sizes are regressed as log(size / size_scale_px)
  std::string training_json{"{}"};  ///< how it was trained (command, seeds, figures)
};

/// @return the header's two lines (with their newlines).
[[nodiscard]] std::string serialise_cnn_model_header(const CnnModelHeader& header);

/// @brief Reads the two header lines at the start of `bytes`; `weights_offset` is set to the
/// first byte after them.
/// @throws FormatError naming `file` and the byte offset for a file that is not a model, a
/// format version other than kCnnModelFormatVersion, or a header with a missing or bad field.
[[nodiscard]] CnnModelHeader parse_cnn_model_header(std::string_view bytes, const std::string& file,
                                                    std::size_t& weights_offset);

}  // namespace evmocap::detect

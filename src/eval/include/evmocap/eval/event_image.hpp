#pragma once

/// @file
/// @brief Pictures of events: an event frame (ON and OFF counts per pixel over a window, drawn
/// in two colours) and simple charts, written as PNG.

#include <array>
#include <cstdint>
#include <evmocap/core/event.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace evmocap::eval {

/// @brief An 8-bit RGB picture, row-major, 3 bytes per pixel.
struct RgbImage {
  int width{0};
  int height{0};
  std::vector<std::uint8_t> pixels;

  RgbImage() = default;
  RgbImage(int w, int h, std::uint8_t grey)
      : width(w),
        height(h),
        pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3, grey) {}
  /// @return the index of pixel (x, y)'s red byte.
  [[nodiscard]] std::size_t offset(int x, int y) const {
    return (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
            static_cast<std::size_t>(x)) *
           3;
  }
  void set(int x, int y, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    std::uint8_t* p = &pixels[offset(x, y)];
    p[0] = r;
    p[1] = g;
    p[2] = b;
  }
};

/// @brief ON/OFF event counts per pixel.
class EventFrame {
 public:
  explicit EventFrame(SensorGeometry geometry);
  void add(EventSpan events);
  void clear();
  [[nodiscard]] std::uint64_t events() const { return events_; }
  /// @brief Draws the frame: dark grey where nothing happened, ON in warm, OFF in cool colours,
  /// brighter with more events; each sensor pixel becomes scale x scale pixels.
  [[nodiscard]] RgbImage draw(int scale = 1) const;

 private:
  SensorGeometry geometry_;
  std::vector<std::uint32_t> on_;
  std::vector<std::uint32_t> off_;
  std::uint64_t events_{0};
};

/// @brief A bar chart of `values` over x, with axis labels and optional marked x positions.
[[nodiscard]] RgbImage draw_bar_chart(const std::vector<double>& x,
                                      const std::vector<double>& values, const std::string& title,
                                      const std::string& x_label, const std::string& y_label,
                                      const std::vector<double>& marks = {}, int width = 900,
                                      int height = 420);

/// @brief Puts images side by side (tops aligned) with a gap.
[[nodiscard]] RgbImage side_by_side(const std::vector<RgbImage>& images, int gap_px = 8);
/// @brief Writes a caption above an image.
[[nodiscard]] RgbImage with_caption(const RgbImage& image, const std::string& caption);

/// @brief Shapes drawn over a picture: what was observed, estimated and true.
enum class OverlayShape { kRing, kCross, kSquare };

/// @brief Draws a shape of `size_px` centred on (x_px, y_px) in picture pixels, colour RGB.
void draw_overlay(RgbImage& image, double x_px, double y_px, OverlayShape shape,
                  std::array<std::uint8_t, 3> colour, int size_px = 6);
/// @brief Draws a thin line between two picture points.
void draw_overlay_line(RgbImage& image, double x0_px, double y0_px, double x1_px, double y1_px,
                       std::array<std::uint8_t, 3> colour);
/// @brief Draws a thin axis-aligned rectangle between two picture corners.
void draw_overlay_rectangle(RgbImage& image, double x_min_px, double y_min_px, double x_max_px,
                            double y_max_px, std::array<std::uint8_t, 3> colour);
/// @brief Writes a short text with its baseline's left end at a picture point.
void draw_label(RgbImage& image, double x_px, double y_px, const std::string& text,
                std::array<std::uint8_t, 3> colour);
/// @brief Writes a legend line at the picture's bottom left, `row` lines up from the bottom.
void draw_legend(RgbImage& image, int row, const std::string& text,
                 std::array<std::uint8_t, 3> colour);

/// @brief Writes a PNG. @throws IoError.
void write_png(const RgbImage& image, const std::filesystem::path& path);

}  // namespace evmocap::eval

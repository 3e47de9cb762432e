#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/event_image.hpp>
#include <opencv2/imgproc.hpp>

namespace evmocap::eval {
namespace {

cv::Mat to_mat(const RgbImage& image) {
  cv::Mat bgr(image.height, image.width, CV_8UC3);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = &image.pixels[image.offset(x, y)];
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);
    }
  return bgr;
}

RgbImage from_mat(const cv::Mat& bgr) {
  RgbImage image(bgr.cols, bgr.rows, 0);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b v = bgr.at<cv::Vec3b>(y, x);
      image.set(x, y, v[2], v[1], v[0]);
    }
  return image;
}

std::string format_number(double value) {
  char text[32];
  if (std::abs(value) >= 1e7 || (std::abs(value) < 1e-2 && value != 0.0))
    std::snprintf(text, sizeof text, "%.1e", value);
  else if (std::abs(value) >= 100.0 || std::abs(value - std::round(value)) < 1e-9)
    std::snprintf(text, sizeof text, "%.0f", value);
  else
    std::snprintf(text, sizeof text, "%.2f", value);
  return text;
}

}  // namespace

EventFrame::EventFrame(SensorGeometry geometry)
    : geometry_(geometry),
      on_(static_cast<std::size_t>(geometry.width) * geometry.height, 0),
      off_(on_.size(), 0) {}

void EventFrame::add(EventSpan events) {
  for (const Event& e : events) {
    if (!geometry_.contains(e.x, e.y)) continue;
    const std::size_t i = static_cast<std::size_t>(e.y) * geometry_.width + e.x;
    (e.polarity == kOn ? on_ : off_)[i] += 1;
  }
  events_ += events.size();
}

void EventFrame::clear() {
  std::fill(on_.begin(), on_.end(), 0);
  std::fill(off_.begin(), off_.end(), 0);
  events_ = 0;
}

RgbImage EventFrame::draw(int scale) const {
  scale = std::max(scale, 1);
  RgbImage image(geometry_.width * scale, geometry_.height * scale, 30);
  const auto level = [](std::uint32_t count) {
    return count == 0 ? 0.0 : std::min(1.0, 0.45 + 0.18 * std::log2(static_cast<double>(count)));
  };
  for (int y = 0; y < geometry_.height; ++y)
    for (int x = 0; x < geometry_.width; ++x) {
      const std::size_t i =
          static_cast<std::size_t>(y) * geometry_.width + static_cast<std::size_t>(x);
      const double on = level(on_[i]);
      const double off = level(off_[i]);
      if (on == 0.0 && off == 0.0) continue;
      // ON: orange-white, OFF: blue-cyan; both: their mix.
      const double r = 30 + 225 * on + 20 * off;
      const double g = 30 + 140 * on + 150 * off;
      const double b = 30 + 40 * on + 225 * off;
      const auto c = [](double v) { return static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0)); };
      for (int dy = 0; dy < scale; ++dy)
        for (int dx = 0; dx < scale; ++dx)
          image.set(x * scale + dx, y * scale + dy, c(r), c(g), c(b));
    }
  return image;
}

RgbImage draw_bar_chart(const std::vector<double>& x, const std::vector<double>& values,
                        const std::string& title, const std::string& x_label,
                        const std::string& y_label, const std::vector<double>& marks, int width,
                        int height) {
  cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 80;
  const int right = 20;
  const int top = 40;
  const int bottom = 60;
  const int plot_w = width - left - right;
  const int plot_h = height - top - bottom;
  const double x_min = x.empty() ? 0.0 : x.front();
  const double x_max = x.empty() ? 1.0 : x.back();
  double v_max = 0.0;
  for (const double v : values) v_max = std::max(v_max, v);
  if (v_max <= 0.0) v_max = 1.0;
  const auto px = [&](double value) {
    return left + static_cast<int>((value - x_min) / std::max(x_max - x_min, 1e-12) * plot_w);
  };
  const auto py = [&](double value) {
    return top + plot_h - static_cast<int>(value / v_max * plot_h);
  };
  for (const double m : marks)
    cv::line(canvas, {px(m), top}, {px(m), top + plot_h}, cv::Scalar(80, 80, 230), 1, cv::LINE_AA);
  const int bar = std::max(1, plot_w / std::max<int>(1, static_cast<int>(x.size())));
  for (std::size_t i = 0; i < x.size() && i < values.size(); ++i)
    cv::rectangle(canvas, {px(x[i]), py(values[i])}, {px(x[i]) + bar - 1, top + plot_h},
                  cv::Scalar(150, 90, 30), cv::FILLED);
  cv::rectangle(canvas, {left, top}, {left + plot_w, top + plot_h}, cv::Scalar(0, 0, 0), 1);
  const double font = 0.45;
  for (int k = 0; k <= 5; ++k) {
    const double xv = x_min + (x_max - x_min) * k / 5.0;
    cv::line(canvas, {px(xv), top + plot_h}, {px(xv), top + plot_h + 5}, cv::Scalar(0, 0, 0));
    cv::putText(canvas, format_number(xv), {px(xv) - 15, top + plot_h + 20},
                cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const double yv = v_max * k / 5.0;
    cv::putText(canvas, format_number(yv), {5, py(yv) + 4}, cv::FONT_HERSHEY_SIMPLEX, font,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(canvas, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(canvas, x_label, {left + plot_w / 2 - 60, height - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(canvas, y_label, {5, top - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return from_mat(canvas);
}

RgbImage side_by_side(const std::vector<RgbImage>& images, int gap_px) {
  int width = 0;
  int height = 0;
  for (const RgbImage& image : images) {
    width += image.width + (width > 0 ? gap_px : 0);
    height = std::max(height, image.height);
  }
  RgbImage result(width, height, 255);
  int x0 = 0;
  for (const RgbImage& image : images) {
    for (int y = 0; y < image.height; ++y)
      std::copy_n(&image.pixels[image.offset(0, y)], static_cast<std::size_t>(image.width) * 3,
                  &result.pixels[result.offset(x0, y)]);
    x0 += image.width + gap_px;
  }
  return result;
}

RgbImage with_caption(const RgbImage& image, const std::string& caption) {
  const int band = 28;
  cv::Mat canvas(image.height + band, std::max(image.width, 10), CV_8UC3,
                 cv::Scalar(255, 255, 255));
  to_mat(image).copyTo(canvas(cv::Rect(0, band, image.width, image.height)));
  cv::putText(canvas, caption, {4, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return from_mat(canvas);
}

namespace {
cv::Scalar bgr_of(std::array<std::uint8_t, 3> c) {
  return {static_cast<double>(c[2]), static_cast<double>(c[1]), static_cast<double>(c[0])};
}
}  // namespace

void draw_overlay(RgbImage& image, double x_px, double y_px, OverlayShape shape,
                  std::array<std::uint8_t, 3> colour, int size_px) {
  cv::Mat mat = to_mat(image);
  const cv::Point2d centre(x_px, y_px);
  const double half = size_px / 2.0;
  switch (shape) {
    case OverlayShape::kRing:
      cv::circle(mat, centre, std::max(1, size_px / 2), bgr_of(colour), 1, cv::LINE_AA);
      break;
    case OverlayShape::kCross:
      cv::line(mat, centre - cv::Point2d(half, half), centre + cv::Point2d(half, half),
               bgr_of(colour), 1, cv::LINE_AA);
      cv::line(mat, centre - cv::Point2d(half, -half), centre + cv::Point2d(half, -half),
               bgr_of(colour), 1, cv::LINE_AA);
      break;
    case OverlayShape::kSquare:
      cv::rectangle(mat, centre - cv::Point2d(half, half), centre + cv::Point2d(half, half),
                    bgr_of(colour), 1, cv::LINE_AA);
      break;
  }
  image = from_mat(mat);
}

void draw_overlay_line(RgbImage& image, double x0_px, double y0_px, double x1_px, double y1_px,
                       std::array<std::uint8_t, 3> colour) {
  cv::Mat mat = to_mat(image);
  cv::line(mat, cv::Point2d(x0_px, y0_px), cv::Point2d(x1_px, y1_px), bgr_of(colour), 1,
           cv::LINE_AA);
  image = from_mat(mat);
}

void draw_overlay_rectangle(RgbImage& image, double x_min_px, double y_min_px, double x_max_px,
                            double y_max_px, std::array<std::uint8_t, 3> colour) {
  cv::Mat mat = to_mat(image);
  cv::rectangle(mat, cv::Point2d(x_min_px, y_min_px), cv::Point2d(x_max_px, y_max_px),
                bgr_of(colour), 1, cv::LINE_AA);
  image = from_mat(mat);
}

void draw_label(RgbImage& image, double x_px, double y_px, const std::string& text,
                std::array<std::uint8_t, 3> colour) {
  cv::Mat mat = to_mat(image);
  cv::putText(mat, text, cv::Point(static_cast<int>(x_px), static_cast<int>(y_px)),
              cv::FONT_HERSHEY_SIMPLEX, 0.42, bgr_of(colour), 1, cv::LINE_AA);
  image = from_mat(mat);
}

void draw_legend(RgbImage& image, int row, const std::string& text,
                 std::array<std::uint8_t, 3> colour) {
  cv::Mat mat = to_mat(image);
  cv::putText(mat, text, {6, image.height - 8 - 16 * row}, cv::FONT_HERSHEY_SIMPLEX, 0.42,
              bgr_of(colour), 1, cv::LINE_AA);
  image = from_mat(mat);
}

namespace {

// libpng reports errors by longjmp: this function holds no C++ object across it.
bool write_png_file(const RgbImage& image, const char* path) {
  std::FILE* file = std::fopen(path, "wb");
  if (file == nullptr) return false;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png == nullptr ? nullptr : png_create_info_struct(png);
  if (png == nullptr || info == nullptr || setjmp(png_jmpbuf(png)) != 0) {
    png_destroy_write_struct(&png, &info);
    std::fclose(file);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width),
               static_cast<png_uint_32>(image.height), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 6);
  png_write_info(png, info);
  for (int y = 0; y < image.height; ++y) png_write_row(png, &image.pixels[image.offset(0, y)]);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return std::fclose(file) == 0;
}

}  // namespace

void write_png(const RgbImage& image, const std::filesystem::path& path) {
  if (image.width <= 0 || image.height <= 0)
    throw IoError("cannot write an empty PNG", path.string());
  std::filesystem::path temporary = path;
  temporary += ".partial-" + std::to_string(::getpid()) + ".png";
  const bool ok = write_png_file(image, temporary.string().c_str());
  std::error_code error;
  if (ok) std::filesystem::rename(temporary, path, error);
  if (!ok || error) {
    std::filesystem::remove(temporary, error);
    throw IoError("cannot write PNG", path.string());
  }
}

}  // namespace evmocap::eval

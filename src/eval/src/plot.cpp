#include <algorithm>
#include <cmath>
#include <cstdio>
#include <evmocap/core/error.hpp>
#include <evmocap/eval/plot.hpp>
#include <fstream>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace evmocap::eval {
namespace {

// What a chart needs from a drawing surface.
class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void line(double x0, double y0, double x1, double y1, Colour c, double width,
                    bool dashed) = 0;
  virtual void rect(double x0, double y0, double x1, double y1, Colour fill, Colour stroke) = 0;
  virtual void text(double x, double y, const std::string& s, double size, bool centred) = 0;
  virtual void dot(double x, double y, Colour c) = 0;
};

std::string rgb(Colour c) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "rgb(%d,%d,%d)", c[0], c[1], c[2]);
  return buffer;
}

class SvgCanvas final : public Canvas {
 public:
  explicit SvgCanvas(int w, int h) {
    out_ << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
         << "\" viewBox=\"0 0 " << w << ' ' << h
         << "\" font-family=\"sans-serif\"><rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  }
  void line(double x0, double y0, double x1, double y1, Colour c, double width,
            bool dashed) override {
    out_ << "<line x1=\"" << x0 << "\" y1=\"" << y0 << "\" x2=\"" << x1 << "\" y2=\"" << y1
         << "\" stroke=\"" << rgb(c) << "\" stroke-width=\"" << width << '"'
         << (dashed ? " stroke-dasharray=\"5,3\"" : "") << "/>\n";
  }
  void rect(double x0, double y0, double x1, double y1, Colour fill, Colour stroke) override {
    out_ << "<rect x=\"" << std::min(x0, x1) << "\" y=\"" << std::min(y0, y1) << "\" width=\""
         << std::abs(x1 - x0) << "\" height=\"" << std::abs(y1 - y0) << "\" fill=\"" << rgb(fill)
         << "\" stroke=\"" << rgb(stroke) << "\"/>\n";
  }
  void text(double x, double y, const std::string& s, double size, bool centred) override {
    out_ << "<text x=\"" << x << "\" y=\"" << y << "\" font-size=\"" << size << '"'
         << (centred ? " text-anchor=\"middle\"" : "") << '>' << xml_escaped(s) << "</text>\n";
  }
  void dot(double x, double y, Colour c) override {
    out_ << "<circle cx=\"" << x << "\" cy=\"" << y << "\" r=\"2\" fill=\"none\" stroke=\""
         << rgb(c) << "\"/>\n";
  }
  std::string finish() { return out_.str() + "</svg>\n"; }

 private:
  std::ostringstream out_;
};

class ImageCanvas final : public Canvas {
 public:
  ImageCanvas(int w, int h) : mat_(h, w, CV_8UC3, cv::Scalar(255, 255, 255)) {}
  void line(double x0, double y0, double x1, double y1, Colour c, double width,
            bool dashed) override {
    const cv::Point2d a(x0, y0);
    const cv::Point2d b(x1, y1);
    const int thickness = std::max(1, static_cast<int>(std::lround(width)));
    if (!dashed) {
      cv::line(mat_, a, b, bgr(c), thickness, cv::LINE_AA);
      return;
    }
    const double length = cv::norm(b - a);
    for (double s = 0.0; s < length; s += 8.0) {
      const double e = std::min(s + 5.0, length);
      cv::line(mat_, a + (b - a) * (s / length), a + (b - a) * (e / length), bgr(c), thickness,
               cv::LINE_AA);
    }
  }
  void rect(double x0, double y0, double x1, double y1, Colour fill, Colour stroke) override {
    cv::rectangle(mat_, cv::Point2d(x0, y0), cv::Point2d(x1, y1), bgr(fill), cv::FILLED);
    cv::rectangle(mat_, cv::Point2d(x0, y0), cv::Point2d(x1, y1), bgr(stroke), 1);
  }
  void text(double x, double y, const std::string& s, double size, bool centred) override {
    const double scale = size / 28.0;
    int baseline = 0;
    const cv::Size extent = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
    const double left = centred ? x - extent.width / 2.0 : x;
    cv::putText(mat_, s, cv::Point2d(left, y), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0),
                1, cv::LINE_AA);
  }
  void dot(double x, double y, Colour c) override {
    cv::circle(mat_, cv::Point2d(x, y), 2, bgr(c), 1, cv::LINE_AA);
  }
  [[nodiscard]] RgbImage finish() const {
    RgbImage image(mat_.cols, mat_.rows, 255);
    for (int y = 0; y < mat_.rows; ++y)
      for (int x = 0; x < mat_.cols; ++x) {
        const cv::Vec3b p = mat_.at<cv::Vec3b>(y, x);
        image.set(x, y, p[2], p[1], p[0]);
      }
    return image;
  }

 private:
  static cv::Scalar bgr(Colour c) { return {double(c[2]), double(c[1]), double(c[0])}; }
  cv::Mat mat_;
};

std::string tick_label(double v) {
  char buffer[32];
  if (v != 0.0 && (std::abs(v) < 0.01 || std::abs(v) >= 1e5))
    std::snprintf(buffer, sizeof buffer, "%.2g", v);
  else
    std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

// A "nice" tick step for a range: 1, 2 or 5 times a power of ten, about five ticks.
double tick_step(double range) {
  if (!(range > 0.0)) return 1.0;
  const double raw = range / 5.0;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * power) return m * power;
  return 10.0 * power;
}

struct Frame {
  double left, top, right, bottom;  // plot area in pixels
  double x_min, x_max, y_min, y_max;
  [[nodiscard]] double px(double x) const {
    return left + (x - x_min) / std::max(x_max - x_min, 1e-300) * (right - left);
  }
  [[nodiscard]] double py(double y) const {
    return bottom - (y - y_min) / std::max(y_max - y_min, 1e-300) * (bottom - top);
  }
};

double quantile(std::vector<double> sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double position = q * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  return sorted[below] + (position - static_cast<double>(below)) * (sorted[above] - sorted[below]);
}

void draw_axes(Canvas& canvas, const Chart& chart, const Frame& f, bool x_ticks) {
  const Colour black{0, 0, 0};
  const Colour grid{225, 225, 225};
  const double y_step = tick_step(f.y_max - f.y_min);
  for (double y = std::ceil(f.y_min / y_step) * y_step; y <= f.y_max + 1e-9 * y_step; y += y_step) {
    canvas.line(f.left, f.py(y), f.right, f.py(y), grid, 1, false);
    canvas.text(f.left - 8, f.py(y) + 4, tick_label(y), 11, false);
  }
  if (x_ticks) {
    const double x_step = tick_step(f.x_max - f.x_min);
    for (double x = std::ceil(f.x_min / x_step) * x_step; x <= f.x_max + 1e-9 * x_step;
         x += x_step) {
      canvas.line(f.px(x), f.bottom, f.px(x), f.bottom + 5, black, 1, false);
      canvas.text(f.px(x), f.bottom + 18, tick_label(x), 11, true);
    }
  }
  canvas.line(f.left, f.bottom, f.right, f.bottom, black, 1, false);
  canvas.line(f.left, f.top, f.left, f.bottom, black, 1, false);
  canvas.text(f.left, 18, chart.title, 15, false);
  canvas.text((f.left + f.right) / 2, chart.height_px - 8.0, chart.x_label, 12, true);
  canvas.text(8, f.top - 4, chart.y_label, 12, false);
}

void draw(Canvas& canvas, const Chart& chart) {
  const double w = chart.width_px;
  const double h = chart.height_px;
  Frame f{70, 40, w - 20, h - 45, 0, 1, 0, 1};
  if (!chart.rows.empty()) f.left = 130;
  if (!chart.lines.empty()) {
    f.x_min = f.y_min = std::numeric_limits<double>::infinity();
    f.x_max = f.y_max = -std::numeric_limits<double>::infinity();
    for (const LineSeries& s : chart.lines)
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        f.x_min = std::min(f.x_min, s.x[i]);
        f.x_max = std::max(f.x_max, s.x[i]);
        f.y_min = std::min(f.y_min, s.y[i]);
        f.y_max = std::max(f.y_max, s.y[i]);
      }
    if (!std::isfinite(f.x_min)) f = {f.left, f.top, f.right, f.bottom, 0, 1, 0, 1};
    const double pad = 0.05 * std::max(f.y_max - f.y_min, 1e-9);
    f.y_min -= pad;
    f.y_max += pad;
    draw_axes(canvas, chart, f, true);
    for (const LineSeries& s : chart.lines)
      for (std::size_t i = 1; i < s.x.size() && i < s.y.size(); ++i)
        if (s.max_step <= 0.0 || s.x[i] - s.x[i - 1] <= s.max_step)
          canvas.line(f.px(s.x[i - 1]), f.py(s.y[i - 1]), f.px(s.x[i]), f.py(s.y[i]), s.colour, 1.5,
                      s.dashed);
    double legend_x = f.left + 10;
    for (const LineSeries& s : chart.lines) {
      canvas.line(legend_x, f.top + 10, legend_x + 20, f.top + 10, s.colour, 2, s.dashed);
      canvas.text(legend_x + 24, f.top + 14, s.name, 11, false);
      legend_x += 30 + 7.0 * static_cast<double>(s.name.size());
    }
    return;
  }
  if (!chart.boxes.empty()) {
    f.y_min = 0.0;
    f.y_max = 0.0;
    for (const BoxSeries& b : chart.boxes)
      for (const double v : b.values) f.y_max = std::max(f.y_max, v);
    if (f.y_max <= 0.0) f.y_max = 1.0;
    f.y_max *= 1.05;
    f.x_min = 0.0;
    f.x_max = static_cast<double>(chart.boxes.size());
    draw_axes(canvas, chart, f, false);
    const Colour blue{40, 80, 200};
    const Colour red{210, 40, 40};
    for (std::size_t k = 0; k < chart.boxes.size(); ++k) {
      std::vector<double> v = chart.boxes[k].values;
      std::sort(v.begin(), v.end());
      const double centre = f.px(static_cast<double>(k) + 0.5);
      const double half = 0.18 * (f.right - f.left) / static_cast<double>(chart.boxes.size());
      canvas.text(centre, f.bottom + 18, chart.boxes[k].name, 12, true);
      if (v.empty()) continue;
      const double q1 = quantile(v, 0.25);
      const double q3 = quantile(v, 0.75);
      const double median = quantile(v, 0.5);
      const double reach = 1.5 * (q3 - q1);
      double low = q1;
      double high = q3;
      for (const double x : v) {
        if (x >= q1 - reach) low = std::min(low, x);
        if (x <= q3 + reach) high = std::max(high, x);
      }
      canvas.line(centre, f.py(low), centre, f.py(q1), Colour{0, 0, 0}, 1, true);
      canvas.line(centre, f.py(q3), centre, f.py(high), Colour{0, 0, 0}, 1, true);
      canvas.line(centre - half / 2, f.py(low), centre + half / 2, f.py(low), Colour{0, 0, 0}, 1,
                  false);
      canvas.line(centre - half / 2, f.py(high), centre + half / 2, f.py(high), Colour{0, 0, 0}, 1,
                  false);
      canvas.rect(centre - half, f.py(q3), centre + half, f.py(q1), {235, 240, 255}, blue);
      canvas.line(centre - half, f.py(median), centre + half, f.py(median), red, 2, false);
      // Outliers, at most a few hundred drawn (evenly picked) to keep files small.
      std::vector<double> outliers;
      for (const double x : v)
        if (x < low || x > high) outliers.push_back(x);
      const std::size_t stride = std::max<std::size_t>(1, outliers.size() / 300);
      for (std::size_t i = 0; i < outliers.size(); i += stride)
        canvas.dot(centre, f.py(outliers[i]), red);
    }
    return;
  }
  // A timeline: one row per label, spans as bars.
  f.x_min = std::numeric_limits<double>::infinity();
  f.x_max = -std::numeric_limits<double>::infinity();
  for (const Span& s : chart.spans) {
    f.x_min = std::min(f.x_min, s.start);
    f.x_max = std::max(f.x_max, s.end);
  }
  if (!std::isfinite(f.x_min)) f.x_min = 0.0, f.x_max = 1.0;
  const double rows = std::max<double>(1.0, static_cast<double>(chart.rows.size()));
  f.y_min = 0.0;
  f.y_max = rows;
  const Colour black{0, 0, 0};
  const double x_step = tick_step(f.x_max - f.x_min);
  for (double x = std::ceil(f.x_min / x_step) * x_step; x <= f.x_max + 1e-9 * x_step; x += x_step) {
    canvas.line(f.px(x), f.top, f.px(x), f.bottom, {225, 225, 225}, 1, false);
    canvas.text(f.px(x), f.bottom + 18, tick_label(x), 11, true);
  }
  canvas.line(f.left, f.bottom, f.right, f.bottom, black, 1, false);
  canvas.text(f.left, 22, chart.title, 15, false);
  canvas.text((f.left + f.right) / 2, h - 8.0, chart.x_label, 12, true);
  const double row_h = (f.bottom - f.top) / rows;
  for (std::size_t r = 0; r < chart.rows.size(); ++r)
    canvas.text(8, f.top + (static_cast<double>(r) + 0.6) * row_h, chart.rows[r], 12, false);
  for (const Span& s : chart.spans) {
    const double y0 = f.top + (s.row + 0.2) * row_h;
    const double x1 = std::max(f.px(s.end), f.px(s.start) + 1.0);
    canvas.rect(f.px(s.start), y0, x1, y0 + 0.6 * row_h, s.colour, s.colour);
  }
}

}  // namespace

std::string xml_escaped(const std::string& text) {
  std::string out;
  for (const char ch : text) {
    if (ch == '<')
      out += "&lt;";
    else if (ch == '>')
      out += "&gt;";
    else if (ch == '&')
      out += "&amp;";
    else
      out += ch;
  }
  return out;
}

std::string chart_svg(const Chart& chart) {
  SvgCanvas canvas(chart.width_px, chart.height_px);
  draw(canvas, chart);
  return canvas.finish();
}

RgbImage chart_image(const Chart& chart) {
  ImageCanvas canvas(chart.width_px, chart.height_px);
  draw(canvas, chart);
  return canvas.finish();
}

void write_chart(const Chart& chart, const std::filesystem::path& stem) {
  std::filesystem::path svg = stem;
  svg += ".svg";
  std::ofstream out(svg, std::ios::binary);
  out << chart_svg(chart);
  if (!out.flush()) throw IoError("cannot write", svg.string());
  std::filesystem::path png = stem;
  png += ".png";
  write_png(chart_image(chart), png);
}

}  // namespace evmocap::eval

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/sim/pixel_model.hpp>
#include <evmocap/sim/simulator.hpp>
#include <limits>
#include <numbers>
#include <random>

#include "scene.hpp"

namespace evmocap::sim {
namespace {

constexpr int kSubRays = 4;  // 2 x 2 samples per pixel for the static background

struct PendingEvent {
  double t_s;
  std::uint16_t x;
  std::uint16_t y;
  std::uint8_t polarity;
};

struct Rect {
  int x_begin{0}, y_begin{0}, x_end{0}, y_end{0};  // half-open
  [[nodiscard]] bool empty() const { return x_end <= x_begin || y_end <= y_begin; }
};

/// A pixel that sees a propeller disc: blades pass over it periodically.
struct BladePixel {
  float blade_albedo;
  float cover;         // fraction of each blade period the pixel is covered
  double q_at_render;  // blade coordinate at the render time; covered iff frac(q) < cover
  double q_rate;       // blade coordinates per second
};

/// Part of an LED's light falling on one pixel during the current interval.
struct Spot {
  std::uint32_t pixel;
  std::uint32_t led;  // index into Impl::leds_
  double lux;
};

struct LedRef {
  std::size_t body;
  const LedConfig* config;
};

/// Samples a pixel index in proportion to a rate table (cumulative sums).
class RateTable {
 public:
  RateTable() = default;
  explicit RateTable(const std::vector<double>& rates) : cumulative_(rates.size()) {
    double sum = 0.0;
    for (std::size_t i = 0; i < rates.size(); ++i) cumulative_[i] = (sum += rates[i]);
  }
  [[nodiscard]] double total() const { return cumulative_.empty() ? 0.0 : cumulative_.back(); }
  [[nodiscard]] std::size_t sample(double u) const {
    const double target = u * total();
    const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), target);
    return std::min(static_cast<std::size_t>(it - cumulative_.begin()), cumulative_.size() - 1);
  }

 private:
  std::vector<double> cumulative_;
};

double fraction(double x) {
  return x - std::floor(x);
}

}  // namespace

class Simulator::Impl {
 public:
  explicit Impl(Scenario scenario)
      : scenario_((validate(scenario), std::move(scenario))),
        camera_(scenario_.sensor.camera),
        width_(static_cast<int>(camera_.width_px())),
        height_(static_cast<int>(camera_.height_px())),
        pixel_count_(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_)),
        pixels_(pixel_count_, scenario_.sensor.pixel, scenario_.seed * 0x9E3779B97F4A7C15ULL + 1),
        random_(scenario_.seed),
        frame_dt_s_(1.0 / scenario_.render_rate_hz) {
    const LightingConfig& light = scenario_.lighting;
    const CameraMotionConfig& shake = scenario_.sensor.motion;
    camera_moves_ =
        scenario_.sensor.carrier != nullptr ||
        (shake.frequency_hz > 0.0 && (shake.amplitude_deg > 0.0 || shake.amplitude_m > 0.0));
    global_light_changes_ =
        (light.flicker_hz > 0.0 && light.flicker_depth > 0.0) || light.strobe_rate_hz > 0.0;
    for (std::size_t b = 0; b < scenario_.bodies.size(); ++b) {
      shapes_.emplace_back(scenario_.bodies[b].frame);
      for (const LedConfig& led : scenario_.bodies[b].leds) leds_.push_back({b, &led});
    }
    build_rays();
    albedo_[0].assign(pixel_count_, 0.0f);
    albedo_[1].assign(pixel_count_, 0.0f);
    depth_.assign(pixel_count_, std::numeric_limits<float>::infinity());
    active_stamp_.assign(pixel_count_, 0);
    blade_stamp_.assign(pixel_count_, 0);
    blade_.resize(pixel_count_);
    spot_stamp_.assign(pixel_count_, 0);
    spot_begin_.assign(pixel_count_, 0);
    spot_count_.assign(pixel_count_, 0);
    build_noise();
    start();
  }

  // ---- setup ----------------------------------------------------------------------------

  /// Camera rays of every pixel centre. The lens is undistorted exactly on a grid every
  /// kRayGrid pixels and interpolated in between (distortion is smooth: the interpolation
  /// error is far below a pixel, and undistorting each pixel would dominate the setup time).
  void build_rays() {
    constexpr int kRayGrid = 8;
    const int grid_w = (width_ - 1) / kRayGrid + 2;
    const int grid_h = (height_ - 1) / kRayGrid + 2;
    std::vector<Eigen::Vector2d> grid(static_cast<std::size_t>(grid_w) *
                                      static_cast<std::size_t>(grid_h));
    for (int gy = 0; gy < grid_h; ++gy)
      for (int gx = 0; gx < grid_w; ++gx) {
        const Eigen::Vector3d ray =
            camera_.unproject(Eigen::Vector2d(gx * kRayGrid, gy * kRayGrid));
        grid[static_cast<std::size_t>(gy * grid_w + gx)] = ray.head<2>() / ray.z();
      }
    rays_.resize(pixel_count_);
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const int gx = x / kRayGrid;
        const int gy = y / kRayGrid;
        const double fx = static_cast<double>(x - gx * kRayGrid) / kRayGrid;
        const double fy = static_cast<double>(y - gy * kRayGrid) / kRayGrid;
        const auto at = [&](int i, int j) {
          return grid[static_cast<std::size_t>((gy + j) * grid_w + gx + i)];
        };
        const Eigen::Vector2d normalized = (1 - fy) * ((1 - fx) * at(0, 0) + fx * at(1, 0)) +
                                           fy * ((1 - fx) * at(0, 1) + fx * at(1, 1));
        rays_[index(x, y)] =
            Eigen::Vector3d(normalized.x(), normalized.y(), 1.0).normalized().cast<float>();
      }
  }

  void build_noise() {
    const NoiseConfig& noise = scenario_.sensor.noise;
    std::mt19937_64 random(scenario_.seed ^ 0xA5A5A5A5ULL);
    std::normal_distribution<double> normal(0.0, 1.0);
    render_background(world_from_camera(0.0), true);
    std::vector<double> leak(pixel_count_);
    std::vector<double> shot(pixel_count_);
    const double ambient = scenario_.lighting.ambient_lux;
    for (std::size_t i = 0; i < pixel_count_; ++i) {
      leak[i] = noise.leak_hz * std::exp(noise.leak_sigma * normal(random) -
                                         0.5 * noise.leak_sigma * noise.leak_sigma);
      const double lux = background_[i] * ambient + scenario_.sensor.pixel.dark_lux;
      shot[i] = noise.shot_hz * std::min(20.0, noise.shot_reference_lux / lux);
    }
    leak_table_ = RateTable(leak);
    shot_table_ = RateTable(shot);
    std::uniform_int_distribution<std::size_t> pick(0, pixel_count_ - 1);
    for (int h = 0; h < noise.hot_pixels; ++h) hot_pixels_.push_back({pick(random), 0.0});
  }

  void start() {
    const double t = 0.0;
    render(t, 0);
    render_spots(t);
    const double lux_scene = detail::scene_lux(scenario_.lighting, t);
    for (std::size_t i = 0; i < pixel_count_; ++i) {
      double lux = albedo_[0][i] * lux_scene;
      if (spot_stamp_[i] == stamp_)
        for (std::uint32_t s = 0; s < spot_count_[i]; ++s) {
          const Spot& spot = spots_[spot_begin_[i] + s];
          if (detail::led_on(*leds_[spot.led].config, t)) lux += spot.lux;
        }
      pixels_.settle(i, lux);
    }
    std::exponential_distribution<double> first(1.0);
    next_leak_s_ = leak_table_.total() > 0 ? first(random_) / leak_table_.total() : kNever;
    next_shot_s_ = shot_table_.total() > 0 ? first(random_) / shot_table_.total() : kNever;
    const double hot_hz = scenario_.sensor.noise.hot_pixel_hz;
    for (auto& hot : hot_pixels_) hot.next_s = hot_hz > 0 ? first(random_) / hot_hz : kNever;
    albedo_[1] = albedo_[0];
    drawn_[1] = drawn_[0];
    current_ = 0;
  }

  // ---- scene ----------------------------------------------------------------------------

  [[nodiscard]] std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
           static_cast<std::size_t>(x);
  }

  [[nodiscard]] RigidTransform world_from_camera(double t_s) const {
    const SensorConfig& sensor = scenario_.sensor;
    if (!camera_moves_) return sensor.world_from_camera;
    RigidTransform pose =
        sensor.world_from_camera * detail::camera_shake(sensor.motion, t_s, scenario_.seed);
    if (sensor.carrier) pose = sensor.carrier->pose_at(t_s) * pose;
    return pose;
  }

  /// Background reflectance; `supersample` averages 2 x 2 rays per pixel (for a static camera,
  /// rendered once).
  void render_background(const RigidTransform& world_from_camera, bool supersample) {
    background_.assign(pixel_count_, 0.0f);
    const BackgroundConfig& bg = scenario_.background;
    const Eigen::Matrix3d rotation = world_from_camera.rotation_matrix();
    const Eigen::Vector3d origin = world_from_camera.translation();
    constexpr double kVoidAlbedo = 0.02;
    static constexpr double kOffsets[kSubRays][2] = {
        {-0.25, -0.25}, {0.25, -0.25}, {-0.25, 0.25}, {0.25, 0.25}};
    const auto albedo_along = [&](const Eigen::Vector3d& ray_camera) {
      const Eigen::Vector3d d = rotation * ray_camera;
      if (!bg.enabled || std::abs(d.z()) < 1e-9) return kVoidAlbedo;
      const double range = (bg.plane_z_m - origin.z()) / d.z();
      if (range <= 0.0) return kVoidAlbedo;
      const Eigen::Vector3d p = origin + range * d;
      return detail::texture_albedo(bg, p.x(), p.y(), scenario_.seed);
    };
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const std::size_t i = index(x, y);
        if (!supersample) {
          background_[i] = static_cast<float>(albedo_along(rays_[i].cast<double>()));
          continue;
        }
        // Sub-pixel rays interpolated from the neighbouring pixels' rays (exact enough at a
        // quarter pixel, and far cheaper than undistorting each).
        double sum = 0.0;
        for (const auto& offset : kOffsets) {
          const int nx = std::clamp(x + (offset[0] > 0 ? 1 : -1), 0, width_ - 1);
          const int ny = std::clamp(y + (offset[1] > 0 ? 1 : -1), 0, height_ - 1);
          const Eigen::Vector3d centre = rays_[i].cast<double>();
          const Eigen::Vector3d ray =
              centre + 0.25 * (rays_[index(nx, y)].cast<double>() - centre) * (nx != x) +
              0.25 * (rays_[index(x, ny)].cast<double>() - centre) * (ny != y);
          sum += albedo_along(ray.normalized());
        }
        background_[i] = static_cast<float>(sum / kSubRays);
      }
  }

  /// Image rectangle that a body's silhouette covers at a pose.
  [[nodiscard]] Rect body_rect(std::size_t body, const RigidTransform& camera_from_body) const {
    Rect rect{width_, height_, 0, 0};
    bool any = false;
    for (const Eigen::Vector3d& point : shapes_[body].outline()) {
      const Eigen::Vector3d p = camera_from_body * point;
      if (p.z() < 0.02) return Rect{0, 0, width_, height_};  // straddles the camera plane
      const auto pixel = camera_.project(p);
      if (!pixel) return Rect{0, 0, width_, height_};
      rect.x_begin = std::min(rect.x_begin, static_cast<int>(std::floor(pixel->x())) - 2);
      rect.y_begin = std::min(rect.y_begin, static_cast<int>(std::floor(pixel->y())) - 2);
      rect.x_end = std::max(rect.x_end, static_cast<int>(std::ceil(pixel->x())) + 3);
      rect.y_end = std::max(rect.y_end, static_cast<int>(std::ceil(pixel->y())) + 3);
      any = true;
    }
    if (!any) return {};
    rect.x_begin = std::max(rect.x_begin, 0);
    rect.y_begin = std::max(rect.y_begin, 0);
    rect.x_end = std::min(rect.x_end, width_);
    rect.y_end = std::min(rect.y_end, height_);
    return rect;
  }

  /// Renders reflectance and depth at t into buffer `target`.
  void render(double t_s, int target) {
    ++stamp_;
    const RigidTransform camera_pose = world_from_camera(t_s);
    std::vector<float>& albedo = albedo_[target];
    if (camera_moves_ || stats_.frames == 0) {
      if (camera_moves_) render_background(camera_pose, false);
      albedo = background_;
      std::fill(depth_.begin(), depth_.end(), std::numeric_limits<float>::infinity());
    } else {
      for (const Rect& r : drawn_[target]) restore(albedo, r);
      for (const Rect& r : depth_drawn_) clear_depth(r);
    }
    drawn_[target].clear();
    depth_drawn_.clear();
    ++stats_.frames;

    // Painter's order: farthest body first.
    const RigidTransform camera_from_world = camera_pose.inverse();
    order_.clear();
    for (std::size_t b = 0; b < scenario_.bodies.size(); ++b) {
      const RigidTransform camera_from_body =
          camera_from_world * scenario_.bodies[b].motion->pose_at(t_s);
      order_.push_back({camera_from_body.translation().norm(), b, camera_from_body});
    }
    std::sort(order_.begin(), order_.end(),
              [](const auto& a, const auto& b) { return a.distance > b.distance; });
    for (const auto& entry : order_) {
      if (!scenario_.bodies[entry.body].has_frame) continue;
      const Rect rect = body_rect(entry.body, entry.camera_from_body);
      if (rect.empty()) continue;
      draw_body(entry.body, entry.camera_from_body, rect, t_s, albedo);
      drawn_[target].push_back(rect);
      depth_drawn_.push_back(rect);
    }
  }

  void restore(std::vector<float>& albedo, const Rect& r) {
    for (int y = r.y_begin; y < r.y_end; ++y)
      std::copy_n(background_.begin() + static_cast<std::ptrdiff_t>(index(r.x_begin, y)),
                  r.x_end - r.x_begin,
                  albedo.begin() + static_cast<std::ptrdiff_t>(index(r.x_begin, y)));
  }

  void clear_depth(const Rect& r) {
    for (int y = r.y_begin; y < r.y_end; ++y)
      std::fill_n(depth_.begin() + static_cast<std::ptrdiff_t>(index(r.x_begin, y)),
                  r.x_end - r.x_begin, std::numeric_limits<float>::infinity());
  }

  void draw_body(std::size_t body, const RigidTransform& camera_from_body, const Rect& rect,
                 double t_s, std::vector<float>& albedo) {
    const detail::BodyShape& shape = shapes_[body];
    const FrameConfig& frame = shape.frame();
    const RigidTransform body_from_camera = camera_from_body.inverse();
    const Eigen::Matrix3f rotation = body_from_camera.rotation_matrix().cast<float>();
    const Eigen::Vector3d origin = body_from_camera.translation();
    const double blades = frame.blades;
    const auto cover = static_cast<float>(frame.blade_width * frame.blades);
    const auto frame_albedo = static_cast<float>(frame.frame_albedo);
    const double pixel_angle = 1.0 / camera_.config().fx_px;
    for (int y = rect.y_begin; y < rect.y_end; ++y)
      for (int x = rect.x_begin; x < rect.x_end; ++x) {
        const std::size_t i = index(x, y);
        const Eigen::Vector3d d = (rotation * rays_[i]).cast<double>();
        if (std::abs(d.z()) < 1e-9) continue;
        // Frame plane z = 0: coverage of the pixel from the signed distance to the outline
        // (analytic anti-aliasing over the pixel's footprint on the plane).
        double frame_range = -origin.z() / d.z();
        float coverage = 0.0f;
        if (frame_range > 0.0) {
          const double px = origin.x() + frame_range * d.x();
          const double py = origin.y() + frame_range * d.y();
          const double footprint = frame_range * pixel_angle / std::max(std::abs(d.z()), 0.2);
          const double distance = shape.frame_distance(px, py);
          coverage = static_cast<float>(std::clamp(0.5 - distance / footprint, 0.0, 1.0));
        }
        if (coverage > 0.0f) {
          albedo[i] = coverage * frame_albedo + (1.0f - coverage) * albedo[i];
          if (coverage >= 0.5f) depth_[i] = std::min(depth_[i], static_cast<float>(frame_range));
        } else {
          frame_range = std::numeric_limits<double>::infinity();
        }
        const auto rotor = shape.hit_rotor(origin, d);
        const bool frame_in_front = coverage >= 0.5f && (!rotor || frame_range < rotor->distance_m);
        if (rotor && !frame_in_front) {
          const double turns = detail::BodyShape::spin(rotor->rotor) * frame.rotor_hz;
          const double rotor_phase = 0.25 * rotor->rotor;  // rotors are not in step
          blade_[i] = BladePixel{
              static_cast<float>(frame.blade_albedo), cover,
              blades * (rotor->angle_rad / (2.0 * std::numbers::pi) - turns * t_s - rotor_phase),
              -blades * turns};
          blade_stamp_[i] = stamp_;
        } else if (coverage >= 0.5f) {
          blade_stamp_[i] = 0;  // a nearer frame hides blades drawn before
        }
      }
  }

  /// LED light on the image during the interval centred on t_s.
  void render_spots(double t_s) {
    spots_.clear();
    const RigidTransform camera_from_world = world_from_camera(t_s).inverse();
    for (std::uint32_t l = 0; l < leds_.size(); ++l) {
      const LedRef& ref = leds_[l];
      const RigidTransform world_from_body = scenario_.bodies[ref.body].motion->pose_at(t_s);
      const RigidTransform camera_from_body = camera_from_world * world_from_body;
      const Eigen::Vector3d p = camera_from_body * ref.config->position_m;
      if (p.z() <= 0.0) continue;
      const auto pixel = camera_.project(p);
      if (!pixel) continue;
      const double distance = p.norm();
      const Eigen::Vector3d toward_camera_body =
          camera_from_body.rotation().conjugate() * (-p / distance);
      const double emission = detail::led_emission(*ref.config, toward_camera_body);
      if (emission <= 0.0) continue;
      const int cx = static_cast<int>(std::lround(pixel->x()));
      const int cy = static_cast<int>(std::lround(pixel->y()));
      if (cx >= 0 && cy >= 0 && cx < width_ && cy < height_ &&
          depth_[index(cx, cy)] < static_cast<float>(distance - 0.01))
        continue;  // behind a body
      const double total_lux = ref.config->intensity_lux * emission / (distance * distance);
      const double sigma = ref.config->spot_sigma_px;
      const int radius = static_cast<int>(std::ceil(3.0 * sigma));
      double weight_sum = 0.0;
      const std::size_t first = spots_.size();
      for (int y = cy - radius; y <= cy + radius; ++y)
        for (int x = cx - radius; x <= cx + radius; ++x) {
          const double dx = x - pixel->x();
          const double dy = y - pixel->y();
          const double w = std::exp(-(dx * dx + dy * dy) / (2.0 * sigma * sigma));
          weight_sum += w;
          if (x < 0 || y < 0 || x >= width_ || y >= height_ || w < 1e-3) continue;
          spots_.push_back({static_cast<std::uint32_t>(index(x, y)), l, w});
        }
      for (std::size_t s = first; s < spots_.size(); ++s) spots_[s].lux *= total_lux / weight_sum;
    }
    std::sort(spots_.begin(), spots_.end(),
              [](const Spot& a, const Spot& b) { return a.pixel < b.pixel; });
    for (std::uint32_t s = 0; s < spots_.size(); ++s) {
      const std::uint32_t pixel = spots_[s].pixel;
      if (spot_stamp_[pixel] != stamp_) {
        spot_stamp_[pixel] = stamp_;
        spot_begin_[pixel] = s;
        spot_count_[pixel] = 0;
      }
      ++spot_count_[pixel];
    }
  }

  // ---- one interval ---------------------------------------------------------------------

  bool step(const std::function<void(EventSpan)>& on_events, GroundTruthSink* truth) {
    const double duration = scenario_.duration_s;
    if (t_s_ >= duration) {
      if (finished_) return false;
      release(kNever, on_events);
      finished_ = true;
      return false;
    }
    const double t0 = t_s_;
    const double t1 = std::min(duration, t0 + frame_dt_s_);
    const int previous = current_;
    const int next = 1 - current_;
    const std::vector<Rect> previous_rects = drawn_[previous];
    render(t1, next);
    render_spots(0.5 * (t0 + t1));

    // Pixels whose light may change in [t0, t1).
    active_.clear();
    const auto add = [this](std::size_t i) {
      if (active_stamp_[i] != stamp_) {
        active_stamp_[i] = stamp_;
        active_.push_back(static_cast<std::uint32_t>(i));
      }
    };
    if (camera_moves_ || global_light_changes_) {
      for (std::size_t i = 0; i < pixel_count_; ++i) add(i);
    } else {
      for (const Rect& r : previous_rects) add_rect(r, add);
      for (const Rect& r : drawn_[next]) add_rect(r, add);
      for (const Spot& spot : spots_) add(spot.pixel);
      for (const std::uint32_t i : unsettled_) add(i);
    }
    unsettled_.clear();

    strobe_edges_.clear();
    detail::strobe_transitions(scenario_.lighting, t0, t1, strobe_edges_);
    const double min_threshold =
        std::min(scenario_.sensor.pixel.threshold_on, scenario_.sensor.pixel.threshold_off);
    const LightingConfig& light = scenario_.lighting;
    const int flicker_steps = light.flicker_hz > 0.0 && light.flicker_depth > 0.0
                                  ? static_cast<int>(std::ceil((t1 - t0) * light.flicker_hz * 16.0))
                                  : 1;
    const double lux_t0 = detail::scene_lux(light, t0);
    const double lux_t1 = detail::scene_lux(light, t1);
    const PixelConfig& pixel_config = scenario_.sensor.pixel;
    std::normal_distribution<double> jitter(0.0, 1.0);
    const double latency_s = pixel_config.latency_us * 1e-6;
    const double jitter_s = pixel_config.latency_jitter_us * 1e-6;
    const double latency_max_s = latency_s + 6.0 * jitter_s;

    for (const std::uint32_t i : active_) {
      const float a0 = albedo_[previous][i];
      const float a1 = albedo_[next][i];
      edges_.clear();
      edges_.push_back(t0);
      const bool lit = spot_stamp_[i] == stamp_;
      if (lit)
        for (std::uint32_t s = 0; s < spot_count_[i]; ++s)
          detail::led_transitions(*leds_[spots_[spot_begin_[i] + s].led].config, t0, t1, edges_);
      const bool bladed = blade_stamp_[i] == stamp_;
      if (bladed) blade_edges(blade_[i], t1, t0, t1);
      edges_.insert(edges_.end(), strobe_edges_.begin(), strobe_edges_.end());
      int steps = flicker_steps;
      if (a0 != a1) {
        const double change = std::abs(std::log((a1 * lux_t1 + pixel_config.dark_lux) /
                                                (a0 * lux_t0 + pixel_config.dark_lux)));
        steps = std::max(steps, static_cast<int>(std::ceil(change / (0.25 * min_threshold))));
      }
      steps = std::min(steps, 64);
      for (int k = 1; k < steps; ++k) edges_.push_back(t0 + (t1 - t0) * k / steps);
      edges_.push_back(t1);
      if (edges_.size() > 2) std::sort(edges_.begin(), edges_.end());

      const auto x = static_cast<std::uint16_t>(i % static_cast<std::size_t>(width_));
      const auto y = static_cast<std::uint16_t>(i / static_cast<std::size_t>(width_));
      const auto emit = [&](double t_s, bool on) {
        const double delay = std::clamp(latency_s + jitter_s * jitter(random_), 0.0, latency_max_s);
        pending_.push_back({t_s + delay, x, y, on ? kOn : kOff});
        ++stats_.signal_events;
      };
      double lux = 0.0;
      for (std::size_t e = 0; e + 1 < edges_.size(); ++e) {
        const double ta = edges_[e];
        const double tb = edges_[e + 1];
        if (!(tb > ta)) continue;
        const double tm = 0.5 * (ta + tb);
        double albedo = a0 + (a1 - a0) * (tm - t0) / (t1 - t0);
        if (bladed) {
          const BladePixel& blade = blade_[i];
          if (fraction(blade.q_at_render + blade.q_rate * (tm - t1)) < blade.cover)
            albedo = blade.blade_albedo;
        }
        lux = albedo * detail::scene_lux(light, tm);
        if (lit)
          for (std::uint32_t s = 0; s < spot_count_[i]; ++s) {
            const Spot& spot = spots_[spot_begin_[i] + s];
            if (detail::led_on(*leds_[spot.led].config, tm)) lux += spot.lux;
          }
        pixels_.integrate(i, ta, tb, lux, emit);
        ++stats_.pixel_updates;
      }
      if (!pixels_.settled(i, lux)) unsettled_.push_back(i);
    }

    add_noise(t1);
    if (truth != nullptr) ground_truth(t1, *truth);
    current_ = next;
    t_s_ = t1;
    release(t1 - latency_max_s - 1e-6, on_events);
    return true;
  }

  template <class Add>
  void add_rect(const Rect& r, Add&& add) {
    for (int y = r.y_begin; y < r.y_end; ++y)
      for (int x = r.x_begin; x < r.x_end; ++x) add(index(x, y));
  }

  /// Times in [t0, t1) at which a blade edge passes a pixel.
  void blade_edges(const BladePixel& blade, double t_render, double t0, double t1) {
    if (blade.q_rate == 0.0) return;
    const double q0 = blade.q_at_render + blade.q_rate * (t0 - t_render);
    const double q1 = blade.q_at_render + blade.q_rate * (t1 - t_render);
    const double low = std::min(q0, q1);
    const double high = std::max(q0, q1);
    for (double n = std::floor(low); n <= high; n += 1.0)
      for (const double edge : {n, n + static_cast<double>(blade.cover)})
        if (edge > low && edge < high)
          edges_.push_back(t_render + (edge - blade.q_at_render) / blade.q_rate);
  }

  /// Noise events up to t1 (each process remembers its next event time).
  void add_noise(double t1) {
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::exponential_distribution<double> gap(1.0);
    const auto push = [&](double t_s, std::size_t i, bool on) {
      pending_.push_back({t_s, static_cast<std::uint16_t>(i % static_cast<std::size_t>(width_)),
                          static_cast<std::uint16_t>(i / static_cast<std::size_t>(width_)),
                          on ? kOn : kOff});
      ++stats_.noise_events;
    };
    while (next_leak_s_ < t1) {
      push(next_leak_s_, leak_table_.sample(uniform(random_)), true);
      next_leak_s_ += gap(random_) / leak_table_.total();
    }
    while (next_shot_s_ < t1) {
      push(next_shot_s_, shot_table_.sample(uniform(random_)), uniform(random_) < 0.5);
      next_shot_s_ += gap(random_) / shot_table_.total();
    }
    const double hot_hz = scenario_.sensor.noise.hot_pixel_hz;
    for (auto& hot : hot_pixels_)
      while (hot.next_s < t1) {
        push(hot.next_s, hot.pixel, uniform(random_) < 0.5);
        hot.next_s += gap(random_) / hot_hz;
      }
  }

  /// Delivers pending events older than `until_s` through the read-out arbiter.
  void release(double until_s, const std::function<void(EventSpan)>& on_events) {
    // What was left from the last call is sorted already: sort the new events and merge.
    const auto earlier = [](const PendingEvent& a, const PendingEvent& b) {
      if (a.t_s != b.t_s) return a.t_s < b.t_s;
      if (a.y != b.y) return a.y < b.y;
      return a.x < b.x;
    };
    const auto fresh = pending_.begin() + static_cast<std::ptrdiff_t>(pending_sorted_);
    std::sort(fresh, pending_.end(), earlier);
    std::inplace_merge(pending_.begin(), fresh, pending_.end(), earlier);
    const ReadoutConfig& readout = scenario_.sensor.readout;
    const double spacing_s = 1.0 / readout.max_rate_eps;
    const double max_delay_s = readout.max_delay_us * 1e-6;
    const double start_us = scenario_.start_time_s * 1e6;
    out_.clear();
    std::size_t released = 0;
    for (; released < pending_.size() && pending_[released].t_s < until_s; ++released) {
      const PendingEvent& e = pending_[released];
      const double t_out = std::max(e.t_s, readout_free_s_);
      const double delay = t_out - e.t_s;
      if (delay > max_delay_s) {
        ++stats_.dropped_events;
        continue;
      }
      stats_.max_readout_delay_us = std::max(stats_.max_readout_delay_us, delay * 1e6);
      readout_free_s_ = t_out + spacing_s;
      const auto t_us = static_cast<std::int64_t>(std::floor(start_us + t_out * 1e6));
      out_.push_back(Event{std::max(t_us, last_t_us_), e.x, e.y, e.polarity});
      last_t_us_ = out_.back().t_us;
    }
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(released));
    pending_sorted_ = pending_.size();
    stats_.events += out_.size();
    if (!out_.empty() && on_events) on_events(EventSpan(out_));
  }

  // ---- ground truth ---------------------------------------------------------------------

  /// Distance along a camera ray to the nearest body frame, other than `skip`.
  [[nodiscard]] double occluder_distance(const RigidTransform& camera_from_world,
                                         const std::vector<RigidTransform>& world_from_body,
                                         const Eigen::Vector3d& ray_camera,
                                         std::size_t skip) const {
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t b = 0; b < world_from_body.size(); ++b) {
      if (b == skip || !scenario_.bodies[b].has_frame) continue;
      const RigidTransform body_from_camera = (camera_from_world * world_from_body[b]).inverse();
      const Eigen::Vector3d origin = body_from_camera.translation();
      const Eigen::Vector3d direction = body_from_camera.rotation() * ray_camera;
      if (const auto hit = shapes_[b].hit_frame(origin, direction))
        nearest = std::min(nearest, *hit);
    }
    return nearest;
  }

  void ground_truth(double t1, GroundTruthSink& truth) {
    const GroundTruthConfig& gt = scenario_.ground_truth;
    const double start = scenario_.start_time_s;
    for (;;) {
      const double t_pose = static_cast<double>(pose_count_) / gt.pose_rate_hz;
      const double t_led = static_cast<double>(led_count_) / gt.led_rate_hz;
      const double t_box =
          gt.box_rate_hz > 0 ? static_cast<double>(box_count_) / gt.box_rate_hz : kNever;
      const double t = std::min({t_pose, t_led, t_box});
      if (t >= t1) break;
      const RigidTransform world_from_camera_now = world_from_camera(t);
      const RigidTransform camera_from_world = world_from_camera_now.inverse();
      poses_.clear();
      for (const BodyConfig& body : scenario_.bodies) poses_.push_back(body.motion->pose_at(t));
      if (t == t_pose) {
        for (std::size_t b = 0; b < poses_.size(); ++b)
          truth.on_pose(start + t, b, poses_[b], camera_from_world * poses_[b]);
        ++pose_count_;
      }
      if (t == t_led) {
        for (const LedRef& ref : leds_) {
          const RigidTransform camera_from_body = camera_from_world * poses_[ref.body];
          const Eigen::Vector3d p = camera_from_body * ref.config->position_m;
          Eigen::Vector2d pixel(-1.0, -1.0);
          bool visible = false;
          if (p.z() > 0.0) {
            if (const auto projected = camera_.project(p)) {
              pixel = *projected;
              const double distance = p.norm();
              const Eigen::Vector3d toward =
                  camera_from_body.rotation().conjugate() * (-p / distance);
              visible = camera_.in_image(pixel) &&
                        detail::led_emission(*ref.config, toward) > 0.0 &&
                        occluder_distance(camera_from_world, poses_, p / distance, kNoBody) >=
                            distance - 0.01;
            }
          }
          truth.on_led(start + t, ref.body, ref.config->id, pixel, visible);
        }
        ++led_count_;
      }
      if (t == t_box) {
        for (std::size_t b = 0; b < poses_.size(); ++b)
          truth.on_box(start + t, b, box(b, camera_from_world));
        ++box_count_;
      }
    }
  }

  [[nodiscard]] BoxTruth box(std::size_t body, const RigidTransform& camera_from_world) const {
    BoxTruth result;
    const RigidTransform camera_from_body = camera_from_world * poses_[body];
    double x_min = std::numeric_limits<double>::infinity();
    double y_min = x_min;
    double x_max = -x_min;
    double y_max = -x_min;
    std::size_t seen = 0;
    // The silhouette's outline and the LEDs, which may stick out below it.
    std::vector<Eigen::Vector3d> outline = shapes_[body].outline();
    for (const LedConfig& led : scenario_.bodies[body].leds) outline.push_back(led.position_m);
    for (const Eigen::Vector3d& point : outline) {
      const Eigen::Vector3d p = camera_from_body * point;
      if (p.z() <= 0.0) continue;
      const auto pixel = camera_.project(p);
      if (!pixel) continue;
      x_min = std::min(x_min, pixel->x());
      y_min = std::min(y_min, pixel->y());
      x_max = std::max(x_max, pixel->x());
      y_max = std::max(y_max, pixel->y());
      if (!camera_.in_image(*pixel)) continue;
      const double distance = p.norm();
      if (occluder_distance(camera_from_world, poses_, p / distance, body) >= distance - 0.01)
        ++seen;
    }
    const double w = camera_.width_px() - 1.0;
    const double h = camera_.height_px() - 1.0;
    if (x_max < 0.0 || y_max < 0.0 || x_min > w || y_min > h || !std::isfinite(x_min))
      return result;
    result.in_image = true;
    result.x_min_px = std::clamp(x_min, 0.0, w);
    result.y_min_px = std::clamp(y_min, 0.0, h);
    result.x_max_px = std::clamp(x_max, 0.0, w);
    result.y_max_px = std::clamp(y_max, 0.0, h);
    result.visible_fraction = static_cast<double>(seen) / static_cast<double>(outline.size());
    return result;
  }

  // ---- state ----------------------------------------------------------------------------

  static constexpr double kNever = std::numeric_limits<double>::infinity();
  static constexpr std::size_t kNoBody = std::numeric_limits<std::size_t>::max();

  Scenario scenario_;
  CameraModel camera_;
  int width_;
  int height_;
  std::size_t pixel_count_;
  PixelArray pixels_;
  std::mt19937_64 random_;
  double frame_dt_s_;
  bool camera_moves_{false};
  bool global_light_changes_{false};

  std::vector<detail::BodyShape> shapes_;
  std::vector<LedRef> leds_;
  std::vector<Eigen::Vector3f> rays_;
  std::vector<float> background_;
  std::vector<float> albedo_[2];
  std::vector<Rect> drawn_[2];
  std::vector<float> depth_;
  std::vector<Rect> depth_drawn_;
  int current_{0};
  std::uint32_t stamp_{0};
  std::vector<std::uint32_t> active_stamp_;
  std::vector<std::uint32_t> active_;
  std::vector<std::uint32_t> unsettled_;
  std::vector<std::uint32_t> blade_stamp_;
  std::vector<BladePixel> blade_;
  std::vector<Spot> spots_;
  std::vector<std::uint32_t> spot_stamp_;
  std::vector<std::uint32_t> spot_begin_;
  std::vector<std::uint32_t> spot_count_;
  std::vector<double> edges_;
  std::vector<double> strobe_edges_;
  struct Ordered {
    double distance;
    std::size_t body;
    RigidTransform camera_from_body;
  };
  std::vector<Ordered> order_;

  RateTable leak_table_;
  RateTable shot_table_;
  struct HotPixel {
    std::size_t pixel;
    double next_s;
  };
  std::vector<HotPixel> hot_pixels_;
  double next_leak_s_{kNever};
  double next_shot_s_{kNever};

  std::vector<PendingEvent> pending_;
  std::size_t pending_sorted_{0};  // leading part of pending_ already in time order
  std::vector<Event> out_;
  double readout_free_s_{-kNever};
  std::int64_t last_t_us_{std::numeric_limits<std::int64_t>::min()};

  std::vector<RigidTransform> poses_;
  std::uint64_t pose_count_{0};
  std::uint64_t led_count_{0};
  std::uint64_t box_count_{0};

  double t_s_{0.0};
  bool finished_{false};

 public:
  SimulationStats stats_;
  friend class Simulator;
};

Simulator::Simulator(Scenario scenario) : impl_(std::make_unique<Impl>(std::move(scenario))) {}
Simulator::~Simulator() = default;

const Scenario& Simulator::scenario() const {
  return impl_->scenario_;
}
const CameraModel& Simulator::camera() const {
  return impl_->camera_;
}
SensorGeometry Simulator::geometry() const {
  return {static_cast<std::uint16_t>(impl_->width_), static_cast<std::uint16_t>(impl_->height_)};
}

MarkerModel Simulator::marker_model() const {
  MarkerModel model;
  for (const BodyConfig& body : impl_->scenario_.bodies) {
    if (body.leds.empty()) continue;
    MarkerBody marker_body{body.name, {}};
    for (const LedConfig& led : body.leds)
      marker_body.leds.push_back({led.id, led.frequency_hz, led.position_m, led.code});
    model.bodies.push_back(std::move(marker_body));
  }
  return model;
}

bool Simulator::step(const std::function<void(EventSpan)>& on_events, GroundTruthSink* truth) {
  return impl_->step(on_events, truth);
}

void Simulator::run(const std::function<void(EventSpan)>& on_events, GroundTruthSink* truth,
                    const std::function<void(double)>& progress) {
  while (impl_->step(on_events, truth))
    if (progress) progress(impl_->t_s_ / impl_->scenario_.duration_s);
}

const SimulationStats& Simulator::stats() const {
  return impl_->stats_;
}
double Simulator::time_s() const {
  return impl_->t_s_;
}

}  // namespace evmocap::sim

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/pose/intrinsics.hpp>
#include <map>
#include <opencv2/calib3d.hpp>
#include <vector>

namespace evmocap::pose {
namespace {

struct View {
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
};

cv::Mat camera_matrix(const CameraModel::Config& c) {
  cv::Mat k = cv::Mat::eye(3, 3, CV_64F);
  k.at<double>(0, 0) = c.fx_px;
  k.at<double>(0, 1) = c.skew;
  k.at<double>(0, 2) = c.cx_px;
  k.at<double>(1, 1) = c.fy_px;
  k.at<double>(1, 2) = c.cy_px;
  return k;
}

cv::Mat distortion_of(const CameraModel::Config& c) {
  cv::Mat d = cv::Mat::zeros(1, 5, CV_64F);
  if (c.distortion == DistortionModel::kPlumbBob)
    for (std::size_t i = 0; i < std::min<std::size_t>(c.coefficients.size(), 5); ++i)
      d.at<double>(0, static_cast<int>(i)) = c.coefficients[i];
  return d;
}

CameraModel::Config with(const CameraModel::Config& given, const cv::Mat& k, const cv::Mat& d) {
  CameraModel::Config c = given;
  c.fx_px = k.at<double>(0, 0);
  c.fy_px = k.at<double>(1, 1);
  c.cx_px = k.at<double>(0, 2);
  c.cy_px = k.at<double>(1, 2);
  c.skew = 0.0;
  c.distortion = DistortionModel::kPlumbBob;
  c.coefficients.assign(5, 0.0);
  for (int i = 0; i < 5; ++i) c.coefficients[static_cast<std::size_t>(i)] = d.at<double>(0, i);
  return c;
}

/// Up to `wanted` of `all`, spread evenly.
void spread(const std::vector<View>& all, std::size_t wanted,
            std::vector<std::vector<cv::Point3f>>& object,
            std::vector<std::vector<cv::Point2f>>& image) {
  object.clear();
  image.clear();
  wanted = std::min(all.size(), wanted);
  for (std::size_t k = 0; k < wanted; ++k) {
    const View& view = all[k * all.size() / wanted];
    object.push_back(view.object);
    image.push_back(view.image);
  }
}

/// Every time at which some body shows all of its LEDs (at least four).
std::vector<View> full_views(const MarkerModel& model,
                             std::span<const MarkerObservation> observations) {
  std::map<std::pair<std::int64_t, std::size_t>, std::map<int, cv::Point2f>> seen;
  for (const MarkerObservation& o : observations)
    if (o.body < model.bodies.size())
      seen[{o.t_us, o.body}][o.marker] =
          cv::Point2f(static_cast<float>(o.u_px), static_cast<float>(o.v_px));
  std::vector<View> views;
  for (const auto& [key, pixels] : seen) {
    const MarkerBody& body = model.bodies[key.second];
    if (body.leds.size() < 4 || pixels.size() < body.leds.size()) continue;
    View view;
    for (const MarkerLed& led : body.leds) {
      const auto pixel = pixels.find(led.id);
      if (pixel == pixels.end()) break;
      view.object.emplace_back(static_cast<float>(led.position_m.x()),
                               static_cast<float>(led.position_m.y()),
                               static_cast<float>(led.position_m.z()));
      view.image.push_back(pixel->second);
    }
    if (view.object.size() == body.leds.size()) views.push_back(std::move(view));
  }
  return views;
}

constexpr std::size_t kOpenCvViews = 40;

/// One LED of a view through the plumb_bob model: intrinsics [fx fy cx cy k1 k2 p1 p2 k3], the
/// view's pose [angle-axis, translation].
struct ViewCost {
  double x, y, z;  // the LED on the target
  double u, v;     // where it was seen
  template <typename T>
  bool operator()(const T* in, const T* pose, T* residual) const {
    const T point[3] = {T(x), T(y), T(z)};
    T c[3];
    ceres::AngleAxisRotatePoint(pose, point, c);
    for (int i = 0; i < 3; ++i) c[i] += pose[3 + i];
    const T xn = c[0] / c[2];
    const T yn = c[1] / c[2];
    const T r2 = xn * xn + yn * yn;
    const T radial = T(1) + r2 * (in[4] + r2 * (in[5] + r2 * in[8]));
    const T xd = xn * radial + T(2) * in[6] * xn * yn + in[7] * (r2 + T(2) * xn * xn);
    const T yd = yn * radial + in[6] * (r2 + T(2) * yn * yn) + T(2) * in[7] * xn * yn;
    residual[0] = in[0] * xd + in[2] - T(u);
    residual[1] = in[1] * yd + in[3] - T(v);
    return true;
  }
};

/// Every view in one bundle adjustment (Ceres, Schur on the intrinsics), started from `k`, `d`;
/// views far worse than the rest (a misread LED) are left out and it is solved again. The
/// intrinsics' standard deviations come from its covariance, scaled by the residuals' variance.
/// @return the RMS distance of the LEDs from their projections, px.
double refine_all_views(std::vector<std::vector<cv::Point3f>>& object,
                        std::vector<std::vector<cv::Point2f>>& image, cv::Mat& k, cv::Mat& d,
                        const CalibrationConfig& config, Calibration* result) {
  std::array<double, 9> in = {k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2),
                              k.at<double>(1, 2), d.at<double>(0, 0), d.at<double>(0, 1),
                              d.at<double>(0, 2), d.at<double>(0, 3), d.at<double>(0, 4)};
  if (!config.radial_k3) in[8] = 0.0;
  if (!config.tangential) in[6] = in[7] = 0.0;
  std::vector<int> fixed;
  if (config.fix_focal_length) {
    fixed.push_back(0);
    fixed.push_back(1);
  }
  if (!config.tangential) {
    fixed.push_back(6);
    fixed.push_back(7);
  }
  if (!config.radial_k3) fixed.push_back(8);
  std::vector<std::array<double, 6>> poses(object.size());
  std::vector<char> posed(object.size(), 0);
  for (std::size_t view = 0; view < object.size(); ++view) {
    // The view's pose from the starting camera.
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(object[view], image[view], k, d, rvec, tvec)) continue;
    posed[view] = 1;
    for (int i = 0; i < 3; ++i) {
      poses[view][static_cast<std::size_t>(i)] = rvec.at<double>(i);
      poses[view][static_cast<std::size_t>(3 + i)] = tvec.at<double>(i);
    }
  }
  std::vector<char> used = posed;
  double rms_px = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    ceres::Problem problem;
    problem.AddParameterBlock(in.data(), 9);
    if (!fixed.empty()) problem.SetManifold(in.data(), new ceres::SubsetManifold(9, fixed));
    std::vector<std::vector<ceres::ResidualBlockId>> blocks(object.size());
    std::size_t leds = 0;
    std::size_t views = 0;
    for (std::size_t view = 0; view < object.size(); ++view) {
      if (!used[view]) continue;
      ++views;
      for (std::size_t i = 0; i < object[view].size(); ++i) {
        const cv::Point3f& p = object[view][i];
        const cv::Point2f& q = image[view][i];
        blocks[view].push_back(
            problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ViewCost, 2, 9, 6>(
                                         new ViewCost{p.x, p.y, p.z, q.x, q.y}),
                                     nullptr, in.data(), poses[view].data()));
        ++leds;
      }
    }
    if (views < 3) throw Error("calibration failed: too few views could be posed");
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_SCHUR;
    options.max_num_iterations = 100;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    rms_px = std::sqrt(2.0 * summary.final_cost / static_cast<double>(leds));
    // Each view's RMS; those far beyond the median are left out of a second pass.
    std::vector<double> errors(object.size(), 0.0);
    std::vector<double> sorted;
    for (std::size_t view = 0; view < object.size(); ++view) {
      if (!used[view]) continue;
      double sum = 0.0;
      for (const ceres::ResidualBlockId id : blocks[view]) {
        double cost = 0.0;
        problem.EvaluateResidualBlock(id, false, &cost, nullptr, nullptr);
        sum += 2.0 * cost;
      }
      errors[view] = std::sqrt(sum / static_cast<double>(blocks[view].size()));
      sorted.push_back(errors[view]);
    }
    const auto middle = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
    std::nth_element(sorted.begin(), middle, sorted.end());
    const double limit = std::max(config.outlier_view_ratio * *middle, 1.0);
    std::size_t rejected = 0;
    for (std::size_t view = 0; view < object.size(); ++view)
      if (used[view] && errors[view] > limit) {
        used[view] = 0;
        ++rejected;
      }
    if (pass == 1 || rejected == 0 ||
        views - rejected < static_cast<std::size_t>(std::max(config.min_views, 3))) {
      if (pass == 0) rejected = 0;
      if (result != nullptr) {
        result->views = static_cast<int>(views);
        result->rms_px = rms_px;
        const double dof =
            std::max(1.0, 2.0 * static_cast<double>(leds) - 6.0 * static_cast<double>(views) - 9.0);
        const double variance = 2.0 * summary.final_cost / dof;
        ceres::Covariance::Options covariance_options;
        covariance_options.algorithm_type = ceres::SPARSE_QR;
        ceres::Covariance covariance(covariance_options);
        std::array<double, 81> block{};
        const std::vector<std::pair<const double*, const double*>> wanted = {
            {in.data(), in.data()}};
        if (covariance.Compute(wanted, &problem))
          covariance.GetCovarianceBlock(in.data(), in.data(), block.data());
        for (std::size_t i = 0; i < 9; ++i)
          result->sigma[i] = std::sqrt(std::max(block[i * 9 + i] * variance, 0.0));
      }
      break;
    }
    if (result != nullptr) result->rejected_views += static_cast<int>(rejected);
  }
  // Only the views used: the image coverage is theirs.
  std::vector<std::vector<cv::Point3f>> kept_object;
  std::vector<std::vector<cv::Point2f>> kept_image;
  for (std::size_t view = 0; view < object.size(); ++view)
    if (used[view]) {
      kept_object.push_back(std::move(object[view]));
      kept_image.push_back(std::move(image[view]));
    }
  object = std::move(kept_object);
  image = std::move(kept_image);
  k.at<double>(0, 0) = in[0];
  k.at<double>(1, 1) = in[1];
  k.at<double>(0, 2) = in[2];
  k.at<double>(1, 2) = in[3];
  for (int i = 0; i < 5; ++i) d.at<double>(0, i) = in[static_cast<std::size_t>(4 + i)];
  return rms_px;
}

/// The median over views of their LEDs' RMS distance from the projections, with the camera
/// held (each view posed by PnP and refined): a misread view does not move it.
double median_view_rms(const std::vector<std::vector<cv::Point3f>>& object,
                       const std::vector<std::vector<cv::Point2f>>& image, const cv::Mat& k,
                       const cv::Mat& d) {
  std::vector<double> errors;
  for (std::size_t view = 0; view < object.size(); ++view) {
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(object[view], image[view], k, d, rvec, tvec)) continue;
    cv::solvePnPRefineLM(object[view], image[view], k, d, rvec, tvec);
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object[view], rvec, tvec, k, d, projected);
    double sum = 0.0;
    for (std::size_t i = 0; i < projected.size(); ++i) {
      const cv::Point2f e = projected[i] - image[view][i];
      sum += e.x * e.x + e.y * e.y;
    }
    errors.push_back(std::sqrt(sum / static_cast<double>(projected.size())));
  }
  if (errors.empty()) throw Error("no view could be posed");
  const auto middle = errors.begin() + static_cast<std::ptrdiff_t>(errors.size() / 2);
  std::nth_element(errors.begin(), middle, errors.end());
  return *middle;
}

}  // namespace

IntrinsicsRefinement refine_intrinsics(const CameraModel& camera, const MarkerModel& model,
                                       std::span<const MarkerObservation> observations,
                                       IntrinsicsRefinementConfig config) {
  IntrinsicsRefinement result{camera, false, 0, 0.0, 0.0, {}};
  const CameraModel::Config& given = camera.config();
  if (given.distortion == DistortionModel::kEquidistant) {
    result.reason = "fisheye lenses are not refined";
    return result;
  }
  std::vector<View> all = full_views(model, observations);
  if (static_cast<int>(all.size()) < config.min_views) {
    result.reason = "only " + std::to_string(all.size()) + " times show every LED of a body";
    return result;
  }
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  spread(all, static_cast<std::size_t>(std::max(config.max_views, 1)), object, image);
  result.views = static_cast<int>(object.size());
  const cv::Size size(static_cast<int>(given.width_px), static_cast<int>(given.height_px));
  const auto camera_matrix = [&] { return pose::camera_matrix(given); };
  cv::Mat distortion = distortion_of(given);
  const int fixed_lens = cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 |
                         cv::CALIB_FIX_K3 | cv::CALIB_FIX_TANGENT_DIST;
  std::vector<cv::Mat> rotations;
  std::vector<cv::Mat> translations;
  try {
    cv::Mat before = camera_matrix();
    cv::Mat before_distortion = distortion.clone();
    result.rms_before_px = cv::calibrateCamera(
        object, image, size, before, before_distortion, rotations, translations,
        fixed_lens | cv::CALIB_FIX_FOCAL_LENGTH | cv::CALIB_FIX_PRINCIPAL_POINT);
    cv::Mat after = camera_matrix();
    cv::Mat after_distortion = distortion.clone();
    result.rms_after_px =
        cv::calibrateCamera(object, image, size, after, after_distortion, rotations, translations,
                            fixed_lens | cv::CALIB_FIX_ASPECT_RATIO);
    const double fx = after.at<double>(0, 0);
    const double fy = after.at<double>(1, 1);
    const double cx = after.at<double>(0, 2);
    const double cy = after.at<double>(1, 2);
    if (!(result.rms_after_px < (1.0 - config.min_rms_improvement) * result.rms_before_px)) {
      result.reason = "the fit improves too little";
      return result;
    }
    if (!(std::abs(fx / given.fx_px - 1.0) <= config.max_focal_change) ||
        !(std::abs(cx - given.cx_px) <= config.max_principal_shift * size.width) ||
        !(std::abs(cy - given.cy_px) <= config.max_principal_shift * size.height)) {
      result.reason = "the refined camera moves implausibly far";
      return result;
    }
    CameraModel::Config refined = given;
    refined.fx_px = fx;
    refined.fy_px = fy;
    refined.cx_px = cx;
    refined.cy_px = cy;
    result.camera = CameraModel(refined);
    result.adopted = true;
  } catch (const cv::Exception& error) {
    result.reason = "calibration failed: " + error.err;
  }
  return result;
}

Calibration calibrate_camera(const CameraModel& initial, const MarkerModel& model,
                             std::span<const MarkerObservation> observations,
                             const CalibrationConfig& config) {
  if (std::none_of(model.bodies.begin(), model.bodies.end(),
                   [](const MarkerBody& b) { return b.leds.size() >= 4; }))
    throw ConfigError("markers", "a calibration target needs four LEDs or more");
  const std::vector<View> all = full_views(model, observations);
  if (static_cast<int>(all.size()) < std::max(config.min_views, 3))
    throw ConfigError("observations", "only " + std::to_string(all.size()) +
                                          " times show every LED of the target (at least " +
                                          std::to_string(config.min_views) + " needed)");
  const CameraModel::Config& given = initial.config();
  const cv::Size size(static_cast<int>(given.width_px), static_cast<int>(given.height_px));
  // A planar target starts itself (Zhang); one that is not needs the given intrinsics.
  bool planar = true;
  for (const View& v : all) {
    cv::Mat points(static_cast<int>(v.object.size()), 3, CV_64F);
    for (int i = 0; i < points.rows; ++i) {
      points.at<double>(i, 0) = v.object[static_cast<std::size_t>(i)].x;
      points.at<double>(i, 1) = v.object[static_cast<std::size_t>(i)].y;
      points.at<double>(i, 2) = v.object[static_cast<std::size_t>(i)].z;
    }
    cv::Mat mean;
    cv::reduce(points, mean, 0, cv::REDUCE_AVG);
    for (int i = 0; i < points.rows; ++i) points.row(i) -= mean;
    cv::Mat w;
    cv::SVD::compute(points, w);
    planar = w.at<double>(2) < 1e-6 * w.at<double>(0);
    break;
  }
  int flags = cv::CALIB_USE_INTRINSIC_GUESS;
  if (config.fix_focal_length) flags |= cv::CALIB_FIX_FOCAL_LENGTH;
  if (!config.radial_k3) flags |= cv::CALIB_FIX_K3;
  if (!config.tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  // OpenCV's solve on a few dozen views starts it (its dense solve grows with the cube of the
  // views); every view then refines it in one sparse bundle adjustment.
  spread(all, std::min<std::size_t>(kOpenCvViews, static_cast<std::size_t>(config.max_views)),
         object, image);
  Calibration result{initial, 0.0, 0, 0, static_cast<int>(all.size()), {}, 0.0};
  cv::Mat k = camera_matrix(given);
  cv::Mat d = planar ? cv::Mat::zeros(1, 5, CV_64F) : distortion_of(given);
  std::vector<cv::Mat> rotations, translations;
  cv::Mat sigma_intrinsics, sigma_extrinsics, view_errors;
  const auto solve = [&] {
    return cv::calibrateCamera(
        object, image, size, k, d, rotations, translations, sigma_intrinsics, sigma_extrinsics,
        view_errors, flags,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  };
  try {
    solve();
  } catch (const cv::Exception& error) {
    throw Error("calibration failed: " + error.err);
  }
  spread(all, static_cast<std::size_t>(std::max(config.max_views, 1)), object, image);
  refine_all_views(object, image, k, d, config, &result);
  result.camera = CameraModel(with(given, k, d));
  bool cells[4][4] = {};
  for (const auto& view : image)
    for (const cv::Point2f& p : view) {
      const int cx =
          std::clamp(static_cast<int>(4.0f * p.x / static_cast<float>(size.width)), 0, 3);
      const int cy =
          std::clamp(static_cast<int>(4.0f * p.y / static_cast<float>(size.height)), 0, 3);
      cells[cy][cx] = true;
    }
  int reached = 0;
  for (const auto& row : cells)
    for (const bool c : row) reached += c ? 1 : 0;
  result.coverage = reached / 16.0;
  return result;
}

CameraFit check_camera_fit(const CameraModel& camera, const MarkerModel& model,
                           std::span<const MarkerObservation> observations) {
  CameraFit fit;
  const CameraModel::Config& given = camera.config();
  if (given.distortion == DistortionModel::kEquidistant) return fit;
  const std::vector<View> all = full_views(model, observations);
  if (all.size() < 30) return fit;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  spread(all, 100, object, image);
  try {
    // The given camera as it is (each view posed alone), then calibrated from the same
    // observations: focal length, principal point, k1 and k2.
    fit.rms_px = median_view_rms(object, image, camera_matrix(given), distortion_of(given));
    // The focal length too where the views tell it (a target near and large in the image),
    // else held.
    CalibrationConfig lens;
    lens.tangential = false;
    lens.max_views = 100;
    Calibration refined = calibrate_camera(camera, model, observations, lens);
    if (!(refined.sigma[0] < 0.03 * refined.camera.config().fx_px)) {
      lens.fix_focal_length = true;
      refined = calibrate_camera(camera, model, observations, lens);
    }
    fit.refined = refined.camera.config();
    fit.refined_rms_px =
        median_view_rms(object, image, camera_matrix(fit.refined), distortion_of(fit.refined));
    fit.views = refined.views;
  } catch (const Error&) {
    return fit;
  }
  // A calibration the views cannot hold (its principal point off the image's middle, a lens
  // far from any real one) tells nothing either way.
  const CameraModel::Config& r = fit.refined;
  if (std::abs(r.cx_px - 0.5 * given.width_px) > 0.25 * given.width_px ||
      std::abs(r.cy_px - 0.5 * given.height_px) > 0.25 * given.height_px ||
      std::abs(r.coefficients[0]) > 1.0)
    return fit;
  fit.checked = true;
  // Refining always fits a little better; only a clear gain, of a fit that was not already
  // good, says the file is wrong.
  fit.fits = !(fit.refined_rms_px < 0.7 * fit.rms_px && fit.rms_px - fit.refined_rms_px > 0.1);
  return fit;
}

}  // namespace evmocap::pose

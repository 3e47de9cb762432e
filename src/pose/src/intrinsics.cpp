#include <algorithm>
#include <cmath>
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
  const std::size_t wanted =
      std::min(all.size(), static_cast<std::size_t>(std::max(config.max_views, 1)));
  for (std::size_t k = 0; k < wanted; ++k) {
    const View& view = all[k * all.size() / wanted];
    object.push_back(view.object);
    image.push_back(view.image);
  }
  result.views = static_cast<int>(wanted);
  const cv::Size size(static_cast<int>(given.width_px), static_cast<int>(given.height_px));
  const auto camera_matrix = [&] {
    cv::Mat k = cv::Mat::eye(3, 3, CV_64F);
    k.at<double>(0, 0) = given.fx_px;
    k.at<double>(0, 1) = given.skew;
    k.at<double>(0, 2) = given.cx_px;
    k.at<double>(1, 1) = given.fy_px;
    k.at<double>(1, 2) = given.cy_px;
    return k;
  };
  cv::Mat distortion = cv::Mat::zeros(1, 5, CV_64F);
  for (std::size_t i = 0; i < std::min<std::size_t>(given.coefficients.size(), 5); ++i)
    distortion.at<double>(0, static_cast<int>(i)) = given.coefficients[i];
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

}  // namespace evmocap::pose

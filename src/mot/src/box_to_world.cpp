#include <algorithm>
#include <cmath>
#include <evmocap/mot/box_to_world.hpp>

namespace evmocap::mot {

std::optional<Eigen::Vector3d> box_to_world(const CameraModel& camera,
                                            const WorldPlacement& placement, const ImageBox& box) {
  const Eigen::Vector2d centre(0.5 * (box.x_min_px + box.x_max_px),
                               0.5 * (box.y_min_px + box.y_max_px));
  const Eigen::Vector3d bearing_cam = camera.unproject(centre);
  const Eigen::Vector3d origin = placement.world_from_camera.translation();
  const Eigen::Vector3d bearing = placement.world_from_camera.rotation() * bearing_cam;
  if (placement.plane_z_m) {
    if (std::abs(bearing.z()) < 1e-9) return std::nullopt;
    const double along = (*placement.plane_z_m - origin.z()) / bearing.z();
    if (!(along > 0.0)) return std::nullopt;
    return origin + along * bearing;
  }
  if (placement.drone_width_m) {
    const double size_px = std::max(box.x_max_px - box.x_min_px, box.y_max_px - box.y_min_px);
    if (!(size_px > 0.0) || bearing_cam.z() <= 0.0) return std::nullopt;
    const double focal_px = 0.5 * (camera.config().fx_px + camera.config().fy_px);
    const double depth_m = focal_px * *placement.drone_width_m / size_px;  // along the axis
    return origin + (depth_m / bearing_cam.z()) * bearing;
  }
  return std::nullopt;
}

}  // namespace evmocap::mot

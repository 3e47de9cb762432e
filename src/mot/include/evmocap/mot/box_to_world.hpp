#pragma once

/// @file
/// @brief Where a tracked drone is in metres: its box centre's ray from a camera of known pose,
/// cut by the drones' flight plane (a height in the world) or taken as far as the box size says
/// (a drone of known width looks `f * width / distance` pixels wide).

#include <Eigen/Core>
#include <evmocap/core/camera_model.hpp>
#include <evmocap/core/image_box.hpp>
#include <evmocap/core/rigid_transform.hpp>
#include <optional>

namespace evmocap::mot {

struct WorldPlacement {
  RigidTransform world_from_camera;
  std::optional<double> plane_z_m;      ///< the drones fly at this height
  std::optional<double> drone_width_m;  ///< or: their width, for the range from box size
};

/// @return the world position of the box centre, or nullopt when the ray does not meet the
/// plane in front of the camera (or neither a plane nor a width is given).
[[nodiscard]] std::optional<Eigen::Vector3d> box_to_world(const CameraModel& camera,
                                                          const WorldPlacement& placement,
                                                          const ImageBox& box);

}  // namespace evmocap::mot

#pragma once

/// @file
/// @brief IPPE (Collins and Bartoli, "Infinitesimal Plane-based Pose Estimation", IJCV 2014):
/// the two poses of a planar layout from its image, in closed form, with no allocation beyond
/// the result. A far, small layout has two poses that fit almost equally (a pose and its
/// mirror about the line of sight); IPPE gives both.

#include <Eigen/Core>
#include <array>
#include <evmocap/core/rigid_transform.hpp>
#include <optional>
#include <span>

namespace evmocap::pose {

/// @brief The two IPPE poses (camera from body) of coplanar `points_body` (at least four,
/// not all on one line) seen at `normalized` image coordinates (undistorted, x / z and y / z),
/// each with its translation fitted by least squares; nullopt for a degenerate layout or
/// image. Unrefined: the caller polishes them.
std::optional<std::array<RigidTransform, 2>> ippe(std::span<const Eigen::Vector3d> points_body,
                                                  std::span<const Eigen::Vector2d> normalized);

}  // namespace evmocap::pose

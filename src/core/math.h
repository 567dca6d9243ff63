// Small fixed-size linear algebra used across the engine: Eigen's 3-vectors, 3x3 matrices
// and quaternions. Header only.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace triax {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

}  // namespace triax

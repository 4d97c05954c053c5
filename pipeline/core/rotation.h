// Rotation conversions: quaternion, matrix, axis-angle, both 6D conventions, Euler in any order.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <string_view>

namespace ego4o::core {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
// Unit quaternion, Hamilton product, active rotation; construct as Quat(w, x, y, z).
using Quat = Eigen::Quaterniond;
using Sixd = std::array<double, 6>;

// R_a_b maps coordinates in frame b into frame a (conventions.md).
Mat3 quat_to_matrix(const Quat& q);
Quat matrix_to_quat(const Mat3& R);  // returns w >= 0

// Exponential map: rotation vector (axis * angle, rad) <-> matrix. Stable near 0 and near pi.
Mat3 axis_angle_to_matrix(const Vec3& rotvec);
Vec3 matrix_to_axis_angle(const Mat3& R);  // angle in [0, pi]
Quat axis_angle_to_quat(const Vec3& rotvec);
Vec3 quat_to_axis_angle(const Quat& q);

// Two 6D conventions (conventions.md, "6D rotations"):
//  columns: HumanML3D features, [m00, m10, m20, m01, m11, m21];
//  rows:    the Ego4o encoder's IMU input, [m00, m01, m02, m10, m11, m12].
// The inverses orthonormalise by Gram-Schmidt. An all-zero 6D (an absent sensor) maps back to the zero
// matrix, never to a rotation.
Sixd to_6d_columns(const Mat3& R);
Mat3 from_6d_columns(const Sixd& d);
Sixd to_6d_rows(const Mat3& R);
Mat3 from_6d_rows(const Sixd& d);

// Euler angles. `order` names three axes among X, Y, Z (e.g. "ZYX", "XYZ", "XZX" not allowed: the
// three must be distinct) in the order the matrices are multiplied left to right:
//   euler_to_matrix("ZYX", {a, b, c}) = Rz(a) * Ry(b) * Rx(c).
// This is how BVH lists its channels. Acclaim ASF/AMC write the order in which the rotations are
// applied to a vector ("XYZ" = Rz * Ry * Rx), i.e. the reverse; see acclaim_order_to_product_order.
Mat3 euler_to_matrix(std::string_view order, const Vec3& angles_rad);
Vec3 matrix_to_euler(std::string_view order, const Mat3& R);
// Returns the product order for an Acclaim order string ("XYZ" -> "ZYX"), angles reversed too.
std::string acclaim_order_to_product_order(std::string_view acclaim_order);
// Throws std::invalid_argument unless `order` is a permutation of "XYZ" (case-insensitive).
std::string normalize_euler_order(std::string_view order);

Mat3 rot_x(double a_rad);
Mat3 rot_y(double a_rad);
Mat3 rot_z(double a_rad);
Mat3 axis_rotation(char axis, double a_rad);

// Minimal rotation taking direction a onto direction b (HumanML3D's qbetween). For antiparallel
// vectors it picks a half turn about an axis perpendicular to a (HumanML3D returns NaN there).
Quat quat_between(const Vec3& a, const Vec3& b);

// Geodesic angle between two rotations, rad.
double rotation_angle_between(const Mat3& A, const Mat3& B);

// Spherical interpolation along the shorter arc.
Quat slerp(const Quat& a, const Quat& b, double t);

// Projects a nearly orthogonal matrix onto SO(3) (SVD), e.g. after element-wise interpolation.
Mat3 orthonormalize(const Mat3& M);

}  // namespace ego4o::core

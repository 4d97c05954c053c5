// Rotation conversions used by importers, features, IMU synthesis and the encoder input.
#include "pipeline/core/rotation.h"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

namespace ego4o::core {

namespace {

int axis_index(char c) {
  switch (c) {
    case 'X':
    case 'x':
      return 0;
    case 'Y':
    case 'y':
      return 1;
    case 'Z':
    case 'z':
      return 2;
    default:
      return -1;
  }
}

}  // namespace

Mat3 quat_to_matrix(const Quat& q) { return q.normalized().toRotationMatrix(); }

Quat matrix_to_quat(const Mat3& R) {
  Quat q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return q;
}

Mat3 axis_angle_to_matrix(const Vec3& rotvec) { return quat_to_matrix(axis_angle_to_quat(rotvec)); }

Quat axis_angle_to_quat(const Vec3& rotvec) {
  const double theta = rotvec.norm();
  // sin(theta/2)/theta by its Taylor series near 0 keeps tiny rotations exact.
  const double k = theta < 1e-6 ? 0.5 - theta * theta / 48.0 : std::sin(0.5 * theta) / theta;
  return Quat(std::cos(0.5 * theta), k * rotvec.x(), k * rotvec.y(), k * rotvec.z());
}

Vec3 quat_to_axis_angle(const Quat& q_in) {
  Quat q = q_in.normalized();
  if (q.w() < 0) q.coeffs() *= -1.0;  // angle in [0, pi]
  const Vec3 v = q.vec();
  const double s = v.norm();
  // atan2 keeps full precision near both 0 and pi, unlike acos(w).
  const double theta = 2.0 * std::atan2(s, q.w());
  const double k = s < 1e-9 ? 2.0 / std::max(q.w(), 1e-300) : theta / s;
  return k * v;
}

Vec3 matrix_to_axis_angle(const Mat3& R) { return quat_to_axis_angle(matrix_to_quat(R)); }

Sixd to_6d_columns(const Mat3& R) { return {R(0, 0), R(1, 0), R(2, 0), R(0, 1), R(1, 1), R(2, 1)}; }

Sixd to_6d_rows(const Mat3& R) { return {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2)}; }

namespace {

// Gram-Schmidt as HumanML3D's cont6d_to_matrix: x = n(a); z = n(x cross b); y = z cross x.
// Returns the zero matrix for a degenerate (e.g. all-zero) input.
bool gram_schmidt(const Vec3& a, const Vec3& b, Vec3& x, Vec3& y, Vec3& z) {
  const double na = a.norm();
  if (na < 1e-12) return false;
  x = a / na;
  Vec3 zc = x.cross(b);
  const double nz = zc.norm();
  if (nz < 1e-12) return false;
  z = zc / nz;
  y = z.cross(x);
  return true;
}

}  // namespace

Mat3 from_6d_columns(const Sixd& d) {
  Vec3 x, y, z;
  if (!gram_schmidt(Vec3(d[0], d[1], d[2]), Vec3(d[3], d[4], d[5]), x, y, z)) return Mat3::Zero();
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return R;
}

Mat3 from_6d_rows(const Sixd& d) {
  Vec3 x, y, z;
  if (!gram_schmidt(Vec3(d[0], d[1], d[2]), Vec3(d[3], d[4], d[5]), x, y, z)) return Mat3::Zero();
  Mat3 R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return R;
}

Mat3 rot_x(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Mat3 rot_y(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
Mat3 rot_z(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

Mat3 axis_rotation(char axis, double a) {
  switch (axis_index(axis)) {
    case 0:
      return rot_x(a);
    case 1:
      return rot_y(a);
    case 2:
      return rot_z(a);
    default:
      throw std::invalid_argument(std::string("rotation axis must be X, Y or Z, got '") + axis + "'");
  }
}

std::string normalize_euler_order(std::string_view order) {
  if (order.size() != 3) throw std::invalid_argument("Euler order must have 3 axes, got '" + std::string(order) + "'");
  std::string out;
  int seen = 0;
  for (char c : order) {
    const int i = axis_index(c);
    if (i < 0 || (seen & (1 << i))) {
      throw std::invalid_argument("Euler order must be a permutation of XYZ, got '" + std::string(order) + "'");
    }
    seen |= 1 << i;
    out.push_back(static_cast<char>('X' + i));
  }
  return out;
}

std::string acclaim_order_to_product_order(std::string_view acclaim_order) {
  std::string o = normalize_euler_order(acclaim_order);
  return {o[2], o[1], o[0]};
}

Mat3 euler_to_matrix(std::string_view order, const Vec3& angles_rad) {
  const std::string o = normalize_euler_order(order);
  return axis_rotation(o[0], angles_rad[0]) * axis_rotation(o[1], angles_rad[1]) * axis_rotation(o[2], angles_rad[2]);
}

Vec3 matrix_to_euler(std::string_view order, const Mat3& R) {
  // R = Ri(a) Rj(b) Rk(c). With s = +1 for a cyclic order (XYZ, YZX, ZXY) and -1 otherwise:
  // sin b = s R[i][k]; a = atan2(-s R[j][k], R[k][k]); c = atan2(-s R[i][j], R[i][i]).
  const std::string o = normalize_euler_order(order);
  const int i = axis_index(o[0]), j = axis_index(o[1]), k = axis_index(o[2]);
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const double sb = std::clamp(s * R(i, k), -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::abs(sb) < 1.0 - 1e-12) {
    a = std::atan2(-s * R(j, k), R(k, k));
    c = std::atan2(-s * R(i, j), R(i, i));
  } else {
    // Gimbal lock: only a +/- c is defined; put it all in a (c = 0). Column j of R is then Ri(a) e_j.
    c = 0.0;
    a = std::atan2(s * R(k, j), R(j, j));
  }
  return {a, b, c};
}

Quat quat_between(const Vec3& a, const Vec3& b) {
  const Vec3 axis = a.cross(b);
  const double w = a.norm() * b.norm() + a.dot(b);
  if (w < 1e-12 * std::max(1e-300, a.norm() * b.norm())) {
    // Antiparallel: a half turn about any axis perpendicular to a.
    Vec3 perp = a.cross(Vec3::UnitX());
    if (perp.norm() < 1e-6 * a.norm()) perp = a.cross(Vec3::UnitY());
    perp.normalize();
    return Quat(0.0, perp.x(), perp.y(), perp.z());
  }
  return Quat(w, axis.x(), axis.y(), axis.z()).normalized();
}

double rotation_angle_between(const Mat3& A, const Mat3& B) {
  return quat_to_axis_angle(matrix_to_quat(A.transpose() * B)).norm();
}

Quat slerp(const Quat& a, const Quat& b, double t) {
  Quat bb = b;
  if (a.dot(b) < 0) bb.coeffs() *= -1.0;
  return a.slerp(t, bb).normalized();
}

Mat3 orthonormalize(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) *= -1.0;
  return U * V.transpose();
}

}  // namespace ego4o::core

// Round-trip property tests of every rotation conversion, including angles near 0 and pi.
#include <catch2/catch.hpp>
#include <random>

#include "pipeline/core/rotation.h"

using namespace ego4o::core;

namespace {

// Random rotations, with a share of them right at the hard cases: tiny angles and near half turns.
std::vector<Mat3> sample_rotations(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Mat3> out;
  for (int i = 0; i < n; ++i) {
    Vec3 axis(g(rng), g(rng), g(rng));
    axis.normalize();
    double angle;
    switch (i % 4) {
      case 0:
        angle = 1e-9 + 1e-6 * u(rng);
        break;  // near 0
      case 1:
        angle = M_PI - 1e-7 * u(rng);
        break;  // near pi
      default:
        angle = M_PI * u(rng);
        break;
    }
    out.push_back(Eigen::AngleAxisd(angle, axis).toRotationMatrix());
  }
  out.push_back(Mat3::Identity());
  out.push_back(rot_x(M_PI));
  return out;
}

double max_abs_diff(const Mat3& a, const Mat3& b) { return (a - b).cwiseAbs().maxCoeff(); }

}  // namespace

TEST_CASE("quaternion <-> matrix round trip", "[rotation]") {
  for (const auto& R : sample_rotations(400, 1)) {
    const Quat q = matrix_to_quat(R);
    CHECK(q.w() >= 0.0);
    CHECK(std::abs(q.norm() - 1.0) < 1e-12);
    CHECK(max_abs_diff(quat_to_matrix(q), R) < 1e-12);
  }
}

TEST_CASE("quaternion is (w, x, y, z) and Hamilton", "[rotation]") {
  // 90 degrees about +Z maps +X to +Y (active rotation).
  const Quat q(std::cos(M_PI / 4), 0, 0, std::sin(M_PI / 4));
  const Vec3 v = quat_to_matrix(q) * Vec3::UnitX();
  CHECK(v.isApprox(Vec3::UnitY(), 1e-12));
  // Hamilton product: q1 * q2 applies q2 first.
  const Quat qx = axis_angle_to_quat(Vec3(M_PI / 2, 0, 0));
  CHECK(max_abs_diff(quat_to_matrix(q * qx), rot_z(M_PI / 2) * rot_x(M_PI / 2)) < 1e-12);
}

TEST_CASE("axis-angle round trip near 0 and pi", "[rotation]") {
  for (const auto& R : sample_rotations(400, 2)) {
    const Vec3 r = matrix_to_axis_angle(R);
    CHECK(r.norm() <= M_PI + 1e-12);
    CHECK(max_abs_diff(axis_angle_to_matrix(r), R) < 1e-9);
  }
  // A tiny rotation keeps its exact rotation vector.
  const Vec3 tiny(1e-10, -2e-10, 3e-10);
  CHECK((matrix_to_axis_angle(axis_angle_to_matrix(tiny)) - tiny).norm() < 1e-16);
  const Vec3 half(0, M_PI, 0);
  CHECK(std::abs(matrix_to_axis_angle(axis_angle_to_matrix(half)).norm() - M_PI) < 1e-12);
}

TEST_CASE("6D conventions: columns and rows, named", "[rotation]") {
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Sixd c = to_6d_columns(R);
  CHECK(c[0] == R(0, 0));
  CHECK(c[1] == R(1, 0));
  CHECK(c[2] == R(2, 0));
  CHECK(c[3] == R(0, 1));
  const Sixd r = to_6d_rows(R);
  CHECK(r[1] == R(0, 1));
  CHECK(r[3] == R(1, 0));
  for (const auto& Q : sample_rotations(400, 3)) {
    CHECK(max_abs_diff(from_6d_columns(to_6d_columns(Q)), Q) < 1e-9);
    CHECK(max_abs_diff(from_6d_rows(to_6d_rows(Q)), Q) < 1e-9);
  }
  // An absent sensor's zero 6D decodes to the zero matrix, never a rotation.
  CHECK(from_6d_rows(Sixd{}).isZero());
  CHECK(from_6d_columns(Sixd{}).isZero());
  // Gram-Schmidt repairs a perturbed 6D into a proper rotation.
  Sixd noisy = to_6d_columns(R);
  noisy[1] += 0.05;
  noisy[4] -= 0.03;
  const Mat3 F = from_6d_columns(noisy);
  CHECK(max_abs_diff(F * F.transpose(), Mat3::Identity()) < 1e-12);
  CHECK(std::abs(F.determinant() - 1.0) < 1e-12);
}

TEST_CASE("Euler angles in every order round trip", "[rotation]") {
  const std::vector<std::string> orders = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};
  for (const auto& o : orders) {
    for (const auto& R : sample_rotations(200, 4)) {
      const Vec3 e = matrix_to_euler(o, R);
      INFO("order " << o);
      CHECK(max_abs_diff(euler_to_matrix(o, e), R) < 1e-9);
    }
    // Gimbal lock: the middle angle at +/- 90 degrees.
    const Mat3 L = euler_to_matrix(o, Vec3(0.3, M_PI / 2, -0.2));
    CHECK(max_abs_diff(euler_to_matrix(o, matrix_to_euler(o, L)), L) < 1e-9);
  }
  // Product order: "ZYX" is Rz * Ry * Rx.
  const Vec3 a(0.1, 0.2, 0.3);
  CHECK(max_abs_diff(euler_to_matrix("ZYX", a), rot_z(0.1) * rot_y(0.2) * rot_x(0.3)) < 1e-15);
  CHECK(acclaim_order_to_product_order("XYZ") == "ZYX");
  CHECK_THROWS(euler_to_matrix("XXY", a));
  CHECK_THROWS(euler_to_matrix("XY", a));
}

TEST_CASE("quat_between, slerp and orthonormalize", "[rotation]") {
  const Vec3 a(1, 0, 0), b(0, 0, 1);
  CHECK((quat_to_matrix(quat_between(a, b)) * a).isApprox(b, 1e-12));
  const Vec3 c(-1, 0, 0);  // antiparallel: still a valid half turn
  CHECK((quat_to_matrix(quat_between(a, c)) * a).isApprox(c, 1e-12));
  const Quat q0 = Quat::Identity(), q1 = axis_angle_to_quat(Vec3(0, 1.0, 0));
  CHECK(std::abs(quat_to_axis_angle(slerp(q0, q1, 0.25)).y() - 0.25) < 1e-12);
  Quat q1n = q1;
  q1n.coeffs() *= -1.0;  // same rotation, other hemisphere: slerp takes the short arc
  CHECK(std::abs(quat_to_axis_angle(slerp(q0, q1n, 0.5)).y() - 0.5) < 1e-12);
  const Mat3 R = rot_y(0.4) * rot_x(0.2);
  const Mat3 M = 0.5 * R + 0.5 * rot_y(0.5) * rot_x(0.2);
  const Mat3 O = orthonormalize(M);
  CHECK(max_abs_diff(O * O.transpose(), Mat3::Identity()) < 1e-12);
  CHECK(rotation_angle_between(O, rot_y(0.45) * rot_x(0.2)) < 1e-3);
}

// The UR5e's kinematics by Universal Robots' standard DH table, the second way to compute the
// forward kinematics of scenes/ur5e.xml (its joint bodies, flange and tcp): the scene tests and
// the UR5e IK round trips check MuJoCo's against it.
#pragma once

#include <array>
#include <numbers>

#include <Eigen/Geometry>

namespace tbe::test {

struct Ur5eDhRow {
  double a;      // m
  double d;      // m
  double alpha;  // rad
};
// Frame i = frame i-1 * RotZ(theta) * TransZ(d) * TransX(a) * RotX(alpha), theta = q_i; frame 6
// is the flange.
inline constexpr std::array<Ur5eDhRow, 6> kUr5eDh = {{{0, 0.1625, std::numbers::pi / 2},
                                                      {-0.425, 0, 0},
                                                      {-0.3922, 0, 0},
                                                      {0, 0.1333, std::numbers::pi / 2},
                                                      {0, 0.0997, -std::numbers::pi / 2},
                                                      {0, 0.0996, 0}}};
inline constexpr double kUr5eTcpOffset = 0.1034;  // m, tcp beyond the flange along its z axis

// The UR5e's joint bodies 1..6 (frame i-1 turned by q_i) and the flange (frame 6), in the
// world: the base is turned by pi about z.
inline std::array<Eigen::Isometry3d, 7> ur5e_frames(const std::array<double, 6>& q) {
  std::array<Eigen::Isometry3d, 7> frames;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()));
  for (int i = 0; i < 6; ++i) {
    t.rotate(Eigen::AngleAxisd(q[i], Eigen::Vector3d::UnitZ()));
    frames[i] = t;
    t.translate(Eigen::Vector3d(kUr5eDh[i].a, 0, kUr5eDh[i].d));
    t.rotate(Eigen::AngleAxisd(kUr5eDh[i].alpha, Eigen::Vector3d::UnitX()));
  }
  frames[6] = t;
  return frames;
}

// The tcp: kUr5eTcpOffset beyond the flange along its z axis, the hand not turned.
inline Eigen::Isometry3d ur5e_tcp(const std::array<double, 6>& q) {
  return ur5e_frames(q)[6] * Eigen::Translation3d(0, 0, kUr5eTcpOffset);
}

}  // namespace tbe::test

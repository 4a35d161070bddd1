// The argument checks of box_distance, shared with object_distance (baseline code only).
#pragma once

#include <cstddef>
#include <span>

#include "tbe/kernels/box_distance.hpp"

namespace tbe::kernels::detail {

/// Throws std::invalid_argument("KERNEL: ...") unless every column of poses has length n.
void check_pose_columns(const char* kernel, const BoxPoses& poses, std::size_t n);

/// Throws std::invalid_argument("KERNEL: primitive K: ...") on an unknown type, a negative or
/// non-finite size, a non-finite position, or a matrix that is not a rotation (to 1e-6).
void check_primitives(const char* kernel, std::span<const Primitive> primitives);

/// Copies the (checked) pose columns and the output into a kernel's plain-pointer arguments.
template <class Args>
void set_pose_columns(Args& args, const BoxPoses& poses, std::span<double> distance) {
  args.x = poses.x.data();
  args.y = poses.y.data();
  args.z = poses.z.data();
  args.qw = poses.qw.data();
  args.qx = poses.qx.data();
  args.qy = poses.qy.data();
  args.qz = poses.qz.data();
  args.distance = distance.data();
  args.n = distance.size();
}

}  // namespace tbe::kernels::detail

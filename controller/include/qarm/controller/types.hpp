#pragma once
// Fixed-maximum-size joint-space types: sized at run time (n <= kMaxJoints), never on the heap.

#include <Eigen/Core>
#include <cstdint>

namespace qarm::controller {

inline constexpr int kMaxJoints = 8;

/// A joint-space vector of n <= kMaxJoints entries; storage is inline, so resizing never allocates.
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;
/// An n x n joint-space matrix with inline storage.
using JointMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;

/// Measured joint state in encoder coordinates: position [rad], velocity [rad/s].
struct JointState {
  JointVector position;
  JointVector velocity;

  /// Sizes both vectors for n joints, zeroed; for set-up before the loop.
  void set_zero(int n) {
    position.setZero(n);
    velocity.setZero(n);
  }
};

/// Desired joint trajectory sample: x_d [rad], xdot_d [rad/s], xddot_d [rad/s^2].
struct ReferenceSample {
  JointVector position;
  JointVector velocity;
  JointVector acceleration;

  /// Sizes every vector for n joints, zeroed; for set-up before the loop.
  void set_zero(int n) {
    position.setZero(n);
    velocity.setZero(n);
    acceleration.setZero(n);
  }
};

}  // namespace qarm::controller

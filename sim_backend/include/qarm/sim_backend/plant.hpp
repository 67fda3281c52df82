#pragma once
// The simulated QArm: the true dynamics the controller does not know exactly.
//   (1 + dM) M(q) qdd + (1 + dC) C(q, dq) dq + (1 + dG) G(q) + F(dq) = k_s sat(tau) (lagged)
// M, C, G by recursive Newton-Euler (controller::ChainDynamics, held to KDL's values by its
// tests; optionally with reflected rotor inertia, scaled, and a payload), friction
// F = s_f (Bv dq + Bc tanh(dq / v_s)) + S exp(-(dq / v_S)^2) tanh(dq / v_s) (Coulomb smoothed
// over v_s, friction scaled by s_f, a Stribeck breakaway S above Coulomb), integrated by
// fixed-step RK4 with the command held over each control period and the torque passed
// through a first-order current loop; the measurement is the state some periods ago, with
// 12-bit quantisation, seeded Gaussian noise and the servo's velocity steps.
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Cholesky>

#include "qarm/controller/chain_dynamics.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::sim {

using controller::JointMatrix;
using controller::JointState;
using controller::JointVector;

/// Something in a joint's way: past `position_rad` (above it, or below) the joint meets a
/// spring-damper that only pushes, never pulls (a table, a hand, a padded obstacle).
struct JointWall {
  int joint = 0;  ///< 0-based
  double position_rad = 0.0;
  bool above = true;  ///< the wall is met moving up through position_rad
  double stiffness_nm_per_rad = 1000.0;
  double damping_nm_s_per_rad = 0.0;
};

struct PlantOptions {
  controller::DynamicsOptions true_model;     ///< what the plant has (rotor inertia, payload)
  controller::DynamicsOptions nominal_model;  ///< what the controller believes, for d
  double delta_mass = 0.0;                    ///< Delta M = delta_mass * M
  double delta_coriolis = 0.0;                ///< Delta C = delta_coriolis * C
  double delta_gravity = 0.0;                 ///< Delta G = delta_gravity * G
  bool friction = false;
  double coulomb_smoothing_velocity_rad_s = 0.01;  ///< v_s of tanh(dq / v_s)
  bool torque_saturation = false;                  ///< clamp at the instantaneous torque limit
  bool encoder_quantisation = false;
  double position_noise_counts = 0.0;  ///< std. dev. of encoder noise, before quantisation
  double velocity_noise_rad_s = 0.0;   ///< std. dev. of velocity-channel noise
  int substeps = 5;  ///< RK4 steps per control period, at least; more where the friction is stiff (substeps_for)
  std::uint64_t seed = 1;
  // What a real arm adds that the law's model leaves out. Per-joint values are one number for
  // every joint or one per joint.
  std::vector<double> friction_scale{1.0};         ///< the plant's Bv and Bc over the robot file's
  std::vector<double> stiction_nm{0.0};            ///< breakaway torque above Coulomb [N m]
  double stiction_velocity_rad_s = 0.02;           ///< v_S, the Stribeck velocity of the breakaway
  double velocity_resolution_rad_s = 0.0;          ///< the velocity channel's step (0: continuous)
  int read_delay_cycles = 0;                       ///< the measurement is this many periods old
  double current_lag_s = 0.0;                      ///< time constant of the current loop (0: none)
  std::vector<double> torque_constant_scale{1.0};  ///< torque produced over torque commanded
  std::vector<JointWall> walls;                    ///< obstacles in the joints' way (at most kMaxWalls)
};

/// The most obstacles the plant models.
inline constexpr int kMaxWalls = 8;

/// The longest measurement delay the plant models, in control periods.
inline constexpr int kMaxReadDelayCycles = 10;

class SimulatedPlant {
 public:
  /// Builds both dynamics models; throws std::invalid_argument on a bad model or options.
  SimulatedPlant(const controller::RobotModel& model, const PlantOptions& options, const JointState& initial);
  SimulatedPlant(const SimulatedPlant&) = delete;
  SimulatedPlant& operator=(const SimulatedPlant&) = delete;

  [[nodiscard]] int joint_count() const noexcept { return n_; }

  /// Holds `torque` [N m] (saturated if enabled) for `period_s` and integrates; real-time
  /// safe. Returns false if the dynamics could not be evaluated (state left unchanged).
  bool advance(const JointVector& torque, double period_s) noexcept;

  /// `period_s` with the arm at rest where it is (velocity zero): the simulation's model of
  /// an arm whose torque is off, as if resting on a support. The QArm has no brakes; a real
  /// arm settles under gravity instead. Real-time safe.
  void rest(double period_s) noexcept;

  /// What the sensors report: quantised, noisy encoder angle [rad] and velocity [rad/s];
  /// real-time safe.
  void measure(JointState& measured) noexcept;

  /// The true lumped uncertainty d = qdd - M^-1 (tau - C dq - G) of (2), with the nominal
  /// model and the torque the joints actually receive [rad/s^2]; real-time safe.
  bool lumped_uncertainty(const JointVector& torque, JointVector& d) noexcept;

  /// Kinetic plus potential energy of the true plant [J]; real-time safe. Conserved without
  /// friction and torque only when delta_coriolis equals delta_mass (otherwise the scaled
  /// plant is not a Lagrangian system).
  bool mechanical_energy(double& energy) noexcept;

  /// The torque sat(tau) the joints receive for a command [N m]; real-time safe.
  void saturate(const JointVector& torque, JointVector& applied) const noexcept;

  /// The RK4 steps `period_s` is integrated in: `substeps`, or more where a joint's smoothed
  /// friction is stiff against its inertia (stiction on the light wrist), so that every step h
  /// keeps h c_i / M_ii <= 2, inside RK4's stability bound of 2.78 on a damping of slope c_i.
  [[nodiscard]] int substeps_for(double period_s) const noexcept;

  /// The torque the walls put on the joints at the true state now [N m]; real-time safe.
  void contact_torque(JointVector& torque) const noexcept;

  [[nodiscard]] const JointState& true_state() const noexcept { return state_; }
  [[nodiscard]] double time_s() const noexcept { return time_s_; }
  [[nodiscard]] const PlantOptions& options() const noexcept { return options_; }

 private:
  bool acceleration(const JointVector& q, const JointVector& dq, const JointVector& torque, JointVector& qdd) noexcept;
  /// How much of the current loop's distance to the command is left after `dt` [s].
  [[nodiscard]] double current_decay(double dt) const noexcept;
  /// The torque the joints produce `dt` [s] into a period that commands `applied_`.
  void produced_torque(double dt, JointVector& torque) const noexcept;
  void remember_state() noexcept;
  /// Adds the walls' torque at (q, dq) to `torque`.
  void add_contact(const JointVector& q, const JointVector& dq, JointVector& torque) const noexcept;
  double gaussian() noexcept;

  controller::RobotModel model_;
  PlantOptions options_;
  int n_;
  controller::ChainDynamics true_dynamics_;
  controller::ChainDynamics nominal_dynamics_;
  controller::RigidBodyDynamics true_energy_;  ///< KDL's kinematics, for the potential energy
  JointState state_;
  double time_s_ = 0.0;
  JointVector applied_, coriolis_, gravity_, rhs_;
  JointVector k1q_, k1v_, k2q_, k2v_, k3q_, k3v_, k4q_, k4v_, q_tmp_, dq_tmp_, qdd_;
  JointMatrix mass_;
  Eigen::LDLT<JointMatrix> mass_factor_;
  // The per-joint options, one entry per joint.
  std::array<double, controller::kMaxJoints> friction_scale_{}, stiction_nm_{}, torque_constant_scale_{};
  JointVector current_;  ///< the current loop's output at the period's start, as torque [N m]
  JointVector stage_torque_;
  std::array<JointState, kMaxReadDelayCycles + 1> history_{};  ///< true states, newest at history_head_
  int history_head_ = 0;
  double stable_step_s_ = 0.0;  ///< the longest RK4 step the friction's stiffness allows; 0: no limit
  std::mt19937_64 rng_;
};

}  // namespace qarm::sim

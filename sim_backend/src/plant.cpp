#include "qarm/sim_backend/plant.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace qarm::sim {

SimulatedPlant::SimulatedPlant(const controller::RobotModel& model, const PlantOptions& options,
                               const JointState& initial)
    : model_(model),
      options_(options),
      n_(model.joint_count()),
      true_dynamics_(model, options.true_model),
      nominal_dynamics_(model, options.nominal_model),
      true_energy_(model, options.true_model),
      mass_factor_(n_),
      rng_(options.seed) {
  if (options.substeps < 1) throw std::invalid_argument("plant substeps must be >= 1");
  if (initial.position.size() != n_ || initial.velocity.size() != n_) {
    throw std::invalid_argument("initial state has " + std::to_string(initial.position.size()) + " joints, the robot " +
                                std::to_string(n_));
  }
  const auto per_joint = [this](const std::vector<double>& values, const char* name, double low,
                                std::array<double, controller::kMaxJoints>& out) {
    if (values.size() != 1 && values.size() != static_cast<std::size_t>(n_)) {
      throw std::invalid_argument(std::string("plant ") + name + " needs one value or one per joint");
    }
    for (int i = 0; i < n_; ++i) {
      const double v = values[values.size() == 1 ? 0 : static_cast<std::size_t>(i)];
      if (!std::isfinite(v) || v < low) throw std::invalid_argument(std::string("plant ") + name + " out of range");
      out[static_cast<std::size_t>(i)] = v;
    }
  };
  per_joint(options.friction_scale, "friction_scale", 0.0, friction_scale_);
  per_joint(options.stiction_nm, "stiction_nm", 0.0, stiction_nm_);
  per_joint(options.torque_constant_scale, "torque_constant_scale", 0.0, torque_constant_scale_);
  if (options.walls.size() > static_cast<std::size_t>(kMaxWalls)) {
    throw std::invalid_argument("plant walls: at most " + std::to_string(kMaxWalls));
  }
  for (const JointWall& w : options.walls) {
    if (w.joint < 0 || w.joint >= n_ || !std::isfinite(w.position_rad) || !(w.stiffness_nm_per_rad >= 0.0) ||
        !std::isfinite(w.stiffness_nm_per_rad) || !(w.damping_nm_s_per_rad >= 0.0) ||
        !std::isfinite(w.damping_nm_s_per_rad)) {
      throw std::invalid_argument("plant wall out of range");
    }
  }
  if (options.read_delay_cycles < 0 || options.read_delay_cycles > kMaxReadDelayCycles) {
    throw std::invalid_argument("plant read_delay_cycles must be in 0.." + std::to_string(kMaxReadDelayCycles));
  }
  if (!(options.current_lag_s >= 0.0) || !(options.velocity_resolution_rad_s >= 0.0) ||
      !(options.stiction_velocity_rad_s > 0.0)) {
    throw std::invalid_argument(
        "plant current_lag_s, velocity_resolution_rad_s or stiction_velocity_rad_s out of range");
  }
  state_ = initial;
  for (JointVector* v : {&applied_, &coriolis_, &gravity_, &rhs_, &k1q_, &k1v_, &k2q_, &k2v_, &k3q_, &k3v_, &k4q_,
                         &k4v_, &q_tmp_, &dq_tmp_, &qdd_, &current_, &stage_torque_}) {
    v->setZero(n_);
  }
  mass_.setZero(n_, n_);
  history_.fill(initial);  // before the first period, the sensors have only ever seen the start
  // The friction's steepest slope at rest, c_i = s (B_v + B_c / v_s) + S / v_s, against the
  // inertia at the start: RK4 on qdd = -(c / M) dq is stable for h c / M < 2.78; 2 leaves margin.
  if (!true_dynamics_.evaluate(initial.position, initial.velocity, mass_, coriolis_, gravity_)) {
    throw std::invalid_argument("the plant's dynamics refused the initial state");
  }
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    double slope = stiction_nm_[k] / options.coulomb_smoothing_velocity_rad_s;
    if (options.friction) {
      const controller::JointFriction& f = model.friction[k];
      slope += friction_scale_[k] * (f.viscous_nm_s_per_rad + f.coulomb_nm / options.coulomb_smoothing_velocity_rad_s);
    }
    if (!(slope > 0.0)) continue;
    const double step = 2.0 * (1.0 + options.delta_mass) * mass_(i, i) / slope;
    if (stable_step_s_ == 0.0 || step < stable_step_s_) stable_step_s_ = step;
  }
  mass_.setZero(n_, n_);
}

int SimulatedPlant::substeps_for(double period_s) const noexcept {
  if (!(stable_step_s_ > 0.0)) return options_.substeps;
  const double needed = std::ceil(period_s / stable_step_s_ - 1e-9);
  return std::max(options_.substeps, needed < 1e6 ? static_cast<int>(needed) : 1000000);
}

double SimulatedPlant::current_decay(double dt) const noexcept {
  // The current loop: first order toward the (saturated) command, exact over any interval; with
  // no loop the current is the command at once.
  const double lag = options_.current_lag_s;
  return lag > 0.0 ? std::exp(-dt / lag) : 0.0;
}

void SimulatedPlant::produced_torque(double dt, JointVector& torque) const noexcept {
  // The motor turns the loop's current into torque with its true constant.
  const double decay = current_decay(dt);
  for (int i = 0; i < n_; ++i) {
    const double current = applied_[i] + (current_[i] - applied_[i]) * decay;
    torque[i] = torque_constant_scale_[static_cast<std::size_t>(i)] * current;
  }
}

void SimulatedPlant::remember_state() noexcept {
  history_head_ = (history_head_ + 1) % static_cast<int>(history_.size());
  history_[static_cast<std::size_t>(history_head_)] = state_;
}

void SimulatedPlant::saturate(const JointVector& torque, JointVector& applied) const noexcept {
  applied = torque;
  if (!options_.torque_saturation) return;
  for (int i = 0; i < n_; ++i) {
    const double limit = model_.limits[static_cast<std::size_t>(i)].torque_instantaneous_nm;
    applied[i] = std::clamp(applied[i], -limit, limit);
  }
}

void SimulatedPlant::add_contact(const JointVector& q, const JointVector& dq, JointVector& torque) const noexcept {
  for (const JointWall& w : options_.walls) {
    const double side = w.above ? 1.0 : -1.0;
    const double depth = side * (q[w.joint] - w.position_rad);
    if (depth <= 0.0) continue;
    // A wall pushes the joint back out and never holds it in.
    const double push = w.stiffness_nm_per_rad * depth + w.damping_nm_s_per_rad * side * dq[w.joint];
    if (push > 0.0) torque[w.joint] -= side * push;
  }
}

void SimulatedPlant::contact_torque(JointVector& torque) const noexcept {
  torque.setZero(n_);
  add_contact(state_.position, state_.velocity, torque);
}

bool SimulatedPlant::acceleration(const JointVector& q, const JointVector& dq, const JointVector& torque,
                                  JointVector& qdd) noexcept {
  if (!true_dynamics_.evaluate(q, dq, mass_, coriolis_, gravity_)) return false;
  rhs_ = torque - (1.0 + options_.delta_coriolis) * coriolis_ - (1.0 + options_.delta_gravity) * gravity_;
  add_contact(q, dq, rhs_);
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double direction = std::tanh(dq[i] / options_.coulomb_smoothing_velocity_rad_s);
    if (options_.friction) {
      const controller::JointFriction& f = model_.friction[k];
      rhs_[i] -= friction_scale_[k] * (f.viscous_nm_s_per_rad * dq[i] + f.coulomb_nm * direction);
    }
    if (stiction_nm_[k] > 0.0) {
      const double v = dq[i] / options_.stiction_velocity_rad_s;
      rhs_[i] -= stiction_nm_[k] * std::exp(-v * v) * direction;
    }
  }
  mass_ *= 1.0 + options_.delta_mass;
  mass_factor_.compute(mass_);
  if (mass_factor_.info() != Eigen::Success) return false;
  qdd = mass_factor_.solve(rhs_);
  return qdd.allFinite();
}

bool SimulatedPlant::advance(const JointVector& torque, double period_s) noexcept {
  saturate(torque, applied_);  // the command, held over the period (zero-order hold)
  const int substeps = substeps_for(period_s);
  const double h = period_s / substeps;
  JointVector q = state_.position;
  JointVector dq = state_.velocity;
  for (int s = 0; s < substeps; ++s) {
    // Classic RK4 on (q, dq), the torque taken at each stage's time.
    const double t0 = s * h;
    produced_torque(t0, stage_torque_);
    if (!acceleration(q, dq, stage_torque_, k1v_)) return false;
    k1q_ = dq;
    q_tmp_ = q + 0.5 * h * k1q_;
    dq_tmp_ = dq + 0.5 * h * k1v_;
    produced_torque(t0 + 0.5 * h, stage_torque_);
    if (!acceleration(q_tmp_, dq_tmp_, stage_torque_, k2v_)) return false;
    k2q_ = dq_tmp_;
    q_tmp_ = q + 0.5 * h * k2q_;
    dq_tmp_ = dq + 0.5 * h * k2v_;
    if (!acceleration(q_tmp_, dq_tmp_, stage_torque_, k3v_)) return false;
    k3q_ = dq_tmp_;
    q_tmp_ = q + h * k3q_;
    dq_tmp_ = dq + h * k3v_;
    produced_torque(t0 + h, stage_torque_);
    if (!acceleration(q_tmp_, dq_tmp_, stage_torque_, k4v_)) return false;
    k4q_ = dq_tmp_;
    q += (h / 6.0) * (k1q_ + 2.0 * k2q_ + 2.0 * k3q_ + k4q_);
    dq += (h / 6.0) * (k1v_ + 2.0 * k2v_ + 2.0 * k3v_ + k4v_);
  }
  // The current loop's state at the period's end (its output without the torque constant).
  current_ = applied_ + (current_ - applied_) * current_decay(period_s);
  state_.position = q;
  state_.velocity = dq;
  time_s_ += period_s;
  remember_state();
  return true;
}

double SimulatedPlant::gaussian() noexcept {
  // Box-Muller on the raw engine output: the same sequence on every standard library.
  constexpr double scale = 1.0 / 18446744073709551616.0;  // 2^-64
  const double u1 = (static_cast<double>(rng_()) + 0.5) * scale;
  const double u2 = (static_cast<double>(rng_()) + 0.5) * scale;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

void SimulatedPlant::rest(double period_s) noexcept {
  state_.velocity.setZero();
  current_.setZero(n_);
  time_s_ += period_s;
  remember_state();
}

void SimulatedPlant::measure(JointState& measured) noexcept {
  measured.position.resize(n_);
  measured.velocity.resize(n_);
  const int size = static_cast<int>(history_.size());
  const JointState& seen =
      history_[static_cast<std::size_t>((history_head_ - options_.read_delay_cycles + size) % size)];
  const double resolution = options_.velocity_resolution_rad_s;
  for (int i = 0; i < n_; ++i) {
    const auto counts_per_rev =
        static_cast<double>(model_.actuators[static_cast<std::size_t>(i)].encoder_counts_per_rev);
    const double rad_per_count = 2.0 * std::numbers::pi / counts_per_rev;
    double counts = seen.position[i] / rad_per_count;
    if (options_.position_noise_counts > 0.0) counts += options_.position_noise_counts * gaussian();
    if (options_.encoder_quantisation) counts = std::round(counts);
    measured.position[i] = counts * rad_per_count;
    double velocity = seen.velocity[i];
    if (options_.velocity_noise_rad_s > 0.0) velocity += options_.velocity_noise_rad_s * gaussian();
    if (resolution > 0.0) velocity = resolution * std::round(velocity / resolution);  // whole speed units
    measured.velocity[i] = velocity;
  }
}

bool SimulatedPlant::lumped_uncertainty(const JointVector& torque, JointVector& d) noexcept {
  // The law's view: the command it gave (saturated) through the nominal model; the plant's:
  // what the joints produce now (current loop, torque constant) through the true dynamics.
  saturate(torque, applied_);
  produced_torque(0.0, stage_torque_);
  if (!acceleration(state_.position, state_.velocity, stage_torque_, qdd_)) return false;
  if (!nominal_dynamics_.evaluate(state_.position, state_.velocity, mass_, coriolis_, gravity_)) return false;
  mass_factor_.compute(mass_);
  if (mass_factor_.info() != Eigen::Success) return false;
  d = qdd_ - mass_factor_.solve(applied_ - coriolis_ - gravity_);
  return d.allFinite();
}

bool SimulatedPlant::mechanical_energy(double& energy) noexcept {
  double potential = 0.0;
  if (!true_energy_.mass_matrix(state_.position, mass_) || !true_energy_.potential_energy(state_.position, potential)) {
    return false;
  }
  const double kinetic = 0.5 * (1.0 + options_.delta_mass) * state_.velocity.dot(mass_ * state_.velocity);
  energy = kinetic + (1.0 + options_.delta_gravity) * potential;
  return true;
}

}  // namespace qarm::sim

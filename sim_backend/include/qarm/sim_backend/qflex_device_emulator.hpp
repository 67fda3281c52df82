#pragma once
// A device that speaks the QFLEX-2-style protocol (docs/usb_protocol.md) on top of the
// simulated plant: handshake, modes, the command watchdog, an e-stop input, and faults a test
// can inject (dropped, delayed, corrupted frames, a stalled endpoint, disconnection).
// The caller owns time: every call says what time it is on the device's clock [us].

#include <cstdint>
#include <span>
#include <string>

#include "qarm/controller/robot_model.hpp"
#include "qarm/hal/qflex_protocol.hpp"
#include "qarm/hal/usb_transport.hpp"
#include "qarm/sim_backend/plant.hpp"

namespace qarm::sim {

struct EmulatorOptions {
  std::uint16_t watchdog_ms = 50;
  std::uint32_t device_id = 0x0A4D0001;
  std::string serial = "QARM-EMU-0001";
  std::uint32_t firmware_version = 0x00010000;
  double hold_stiffness_nm_per_rad = 40.0;  ///< the device's own position hold (mode hold)
  double hold_damping_nm_s_per_rad = 2.0;
};

/// Counters of what the device saw.
struct EmulatorCounters {
  long commands = 0;
  long bad_frames = 0;
  long watchdog_trips = 0;
  long states_sent = 0;
};

class QflexDeviceEmulator {
 public:
  /// `plant` and `robot` must outlive the emulator.
  QflexDeviceEmulator(SimulatedPlant& plant, const controller::RobotModel& robot, EmulatorOptions options = {});

  /// A frame from the host (bulk OUT) at device time `now_us`.
  hal::TransferStatus host_sends(std::span<const std::uint8_t> frame, std::int64_t now_us) noexcept;
  /// The device's answer to a bulk IN at `now_us`: a HELLO_REPLY if a HELLO is pending, else
  /// the latest STATE. Integrates the plant up to `now_us` first.
  hal::TransferStatus host_receives(std::span<std::uint8_t> buffer, std::size_t& received,
                                    std::int64_t now_us) noexcept;

  /// The device's own time passing to `now_us` without the host (unplugged, or silent): the
  /// plant moves on and the watchdog runs.
  void tick(std::int64_t now_us) noexcept { advance_to(now_us); }

  // Inputs and injectable faults.
  void set_estop(bool pressed) noexcept { estop_ = pressed; }
  void set_connected(bool connected) noexcept;
  void set_stalled(bool stalled) noexcept { stalled_ = stalled; }
  /// The next `count` IN transfers time out (the frame is lost).
  void drop_next(int count) noexcept { drop_ = count; }
  /// The next `count` STATE frames carry a flipped payload bit (the CRC then fails).
  void corrupt_next(int count) noexcept { corrupt_ = count; }
  /// The next `count` STATE frames repeat the previous one's sequence number and content.
  void repeat_next(int count) noexcept { repeat_ = count; }
  /// Every IN transfer takes this long [us]; longer than the host's timeout is a timeout.
  void set_delay_us(std::int64_t delay_us) noexcept { delay_us_ = delay_us; }
  [[nodiscard]] std::int64_t delay_us() const noexcept { return delay_us_; }
  /// Sets a joint's status bits (over-current, over-temperature, encoder fault).
  void set_joint_status(int joint, std::uint16_t bits) noexcept;

  [[nodiscard]] bool torque_enabled() const noexcept { return torque_enabled_; }
  [[nodiscard]] bool watchdog_tripped() const noexcept { return watchdog_tripped_; }
  [[nodiscard]] bool connected() const noexcept { return connected_; }
  [[nodiscard]] const EmulatorCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] SimulatedPlant& plant() noexcept { return plant_; }
  /// The torque the joints receive now [N m].
  [[nodiscard]] const controller::JointVector& applied_torque() const noexcept { return applied_; }

 private:
  void advance_to(std::int64_t now_us) noexcept;
  void update_torque() noexcept;
  bool faulted() const noexcept;
  void build_state(std::int64_t now_us) noexcept;

  SimulatedPlant& plant_;
  const controller::RobotModel& robot_;
  EmulatorOptions options_;
  int n_;
  EmulatorCounters counters_;

  hal::qflex::Command command_;
  hal::qflex::State state_;
  hal::qflex::FrameBuffer last_frame_{};
  std::size_t last_frame_size_ = 0;
  std::uint16_t state_sequence_ = 0;
  std::uint16_t last_command_sequence_ = 0;
  bool hello_pending_ = false;
  std::uint16_t hello_sequence_ = 0;
  bool torque_enabled_ = false;
  bool fault_latched_ = false;
  bool watchdog_tripped_ = false;
  bool estop_ = false;
  bool connected_ = true;
  bool stalled_ = false;
  int drop_ = 0;
  int corrupt_ = 0;
  int repeat_ = 0;
  std::int64_t delay_us_ = 0;
  std::int64_t now_us_ = -1;
  std::int64_t last_command_us_ = 0;
  controller::JointVector applied_, hold_position_;
  std::array<std::uint16_t, hal::qflex::kMaxJoints> joint_status_{};
};

}  // namespace qarm::sim

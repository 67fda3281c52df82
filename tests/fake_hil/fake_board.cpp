#include "fake_board.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>

#include "board_channels.hpp"
#include "card_options.hpp"
#include "error_messages.hpp"
#include "qarm/config/robot_loader.hpp"

namespace qarm::fake_hil {
namespace {

constexpr double kNotANumber = std::numeric_limits<double>::quiet_NaN();

}  // namespace

FakeBoard::FakeBoard() = default;
FakeBoard::~FakeBoard() = default;

t_error FakeBoard::refuse(t_error number, std::string reason) {
  reason_number_ = number;
  reason_ = std::move(reason);
  return -number;
}

void FakeBoard::create_arm() {
  FakeSettings settings = settings_from_environment();
  auto arm = std::make_unique<ServoArm>(config::load_robot_model(settings.robot_path), settings.initial_position_rad);
  try {
    faults_.add(settings.faults, 0.0);  // last: all or nothing, and nothing after it throws
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string(kFaultsVariable) + ": " + e.what());
  }
  settings_ = std::move(settings);
  arm_ = std::move(arm);
  ticks_ = 0;
}

t_error FakeBoard::open(const char* card_type, const char* identifier, t_card* card) {
  if (card_type == nullptr) return refuse(errors::kCardTypeArgumentIsNull, "hil_open: the card type is null");
  if (identifier == nullptr) return refuse(errors::kCardIdentifierArgumentIsNull, "hil_open: the identifier is null");
  if (card == nullptr) return refuse(errors::kCardArgumentIsNull, "hil_open: the card pointer is null");
  if (std::string_view(card_type) != kBoardType) {
    return refuse(errors::kUnrecognizedBoardType,
                  "no board type '" + std::string(card_type) + "': the fake is a " + kBoardType + " board");
  }
  if (arm_ == nullptr) {
    try {
      create_arm();
    } catch (const std::exception& e) {
      return refuse(hal::hil::kErrorBoardNotFound, std::string("cannot present the board: ") + e.what());
    }
  }
  if (identifier != settings_.board_id) {
    return refuse(hal::hil::kErrorBoardNotFound, "no qarm_usb board '" + std::string(identifier) +
                                                     "' (the fake's is '" + settings_.board_id + "', " +
                                                     kBoardIdVariable + ")");
  }
  if (faults_.unplugged(time_s())) {
    pass_period();
    return refuse(hal::hil::kErrorBoardNotFound, "the qarm_usb board is unplugged (a scheduled unplug, no replug yet)");
  }
  if (open_slot_ >= 0) return refuse(errors::kBoardInUse, "the qarm_usb board is open already: one card at a time");
  arm_->hold_present_positions();
  arm_->sample(held_);
  open_slot_ = next_slot_;
  next_slot_ = 1 - next_slot_;
  *card = &cards_[static_cast<std::size_t>(open_slot_)];
  reason_number_ = 0;
  reason_.clear();
  return 0;
}

bool FakeBoard::is_open_card(t_card card) const noexcept {
  return open_slot_ >= 0 && card == &cards_[static_cast<std::size_t>(open_slot_)];
}

t_error FakeBoard::close(t_card card) noexcept {
  if (!is_open_card(card)) return -hal::hil::kErrorInvalidBoardHandle;
  open_slot_ = -1;
  arm_->hold_present_positions();
  return faults_.unplugged(time_s()) ? -hal::hil::kErrorNoSuchDevice : 0;
}

t_error FakeBoard::set_card_specific_options(t_card card, const char* options, std::size_t size) {
  if (!is_open_card(card)) return refuse(hal::hil::kErrorInvalidBoardHandle, "the board handle is not an open board's");
  if (faults_.unplugged(time_s())) return -hal::hil::kErrorNoSuchDevice;
  if (options == nullptr && size > 0) return refuse(errors::kInvalidArgument, "the options are null");
  return apply_options(options == nullptr ? std::string_view{} : std::string_view(options, strnlen(options, size)));
}

t_error FakeBoard::apply_options(std::string_view text) {
  std::array<bool, kJoints> pwm_allowed{};
  for (int j = 0; j < kJoints; ++j) pwm_allowed[static_cast<std::size_t>(j)] = arm_->has_motor_model(j);
  CardOptions parsed;
  std::string reason;
  const t_error result = parse_card_options(text, settings_.current_mode, pwm_allowed, parsed, reason);
  if (result != 0) return refuse(-result, std::move(reason));
  for (int j = 0; j < kJoints; ++j) {
    if (const auto& drive = parsed.modes[static_cast<std::size_t>(j)]) arm_->set_drive(j, *drive);
  }
  return 0;
}

bool FakeBoard::pass_period() noexcept {
  ++ticks_;
  return arm_->advance(settings_.period_s);
}

t_error FakeBoard::check(const ReadRequest& r) const noexcept {
  if (r.encoder_count > 0) return -errors::kInvalidEncoderInputChannel;
  if (r.digital_count > 0) return -errors::kInvalidDigitalInputChannel;
  if (r.analog_count > 0 && r.analog_channels == nullptr) return -errors::kMissingAnalogInputs;
  if (r.analog_count > 0 && r.analog_values == nullptr) return -errors::kMissingAnalogInputBuffer;
  if (r.other_count > 0 && r.other_channels == nullptr) return -errors::kMissingOtherInputs;
  if (r.other_count > 0 && r.other_values == nullptr) return -errors::kMissingOtherInputBuffer;
  int joint = 0;
  for (t_uint32 k = 0; k < r.analog_count; ++k) {
    if (!decode_analog_input(r.analog_channels[k], joint)) return -errors::kInvalidAnalogInputChannel;
  }
  JointChannel channel;
  for (t_uint32 k = 0; k < r.other_count; ++k) {
    if (!decode_other_input(r.other_channels[k], channel)) return -errors::kInvalidOtherInputChannel;
  }
  return 0;
}

void FakeBoard::fill(const ReadRequest& r, double now_s) const noexcept {
  int joint = 0;
  for (t_uint32 k = 0; k < r.analog_count; ++k) {
    decode_analog_input(r.analog_channels[k], joint);
    r.analog_values[k] = held_.current_a[static_cast<std::size_t>(joint)];
  }
  JointChannel c;
  for (t_uint32 k = 0; k < r.other_count; ++k) {
    decode_other_input(r.other_channels[k], c);
    const auto j = static_cast<std::size_t>(c.joint);
    switch (c.reading) {
      case Reading::Position:
        r.other_values[k] =
            faults_.not_a_number(c.joint, now_s) ? std::numeric_limits<double>::quiet_NaN() : held_.position_rad[j];
        break;
      case Reading::Speed: r.other_values[k] = held_.speed_rad_s[j]; break;
      case Reading::Temperature:
        r.other_values[k] =
            faults_.overtemperature(c.joint, now_s) ? FaultSchedule::kOvertemperatureC : held_.temperature_c[j];
        break;
      case Reading::Pwm: r.other_values[k] = held_.pwm_duty[j]; break;
    }
  }
}

t_error FakeBoard::read(const ReadRequest& r) noexcept {
  ++reads_;
  if (!is_open_card(r.card)) return -hal::hil::kErrorInvalidBoardHandle;
  const double now = time_s();
  if (faults_.unplugged(now)) {
    pass_period();
    return -hal::hil::kErrorNoSuchDevice;
  }
  if (const t_error link = faults_.link_error(now); link != 0) {
    pass_period();
    return link;
  }
  if (const t_error refused = check(r); refused != 0) return refused;
  if (!pass_period()) return -errors::kInvalidState;
  fill(r, now);
  if (!faults_.stale(now)) arm_->sample(held_);
  return 0;
}

t_error FakeBoard::write_other(t_card card, const t_uint32* channels, t_uint32 count, const t_double* values) noexcept {
  ++writes_;
  if (!is_open_card(card)) return -hal::hil::kErrorInvalidBoardHandle;
  const double now = time_s();
  if (faults_.unplugged(now)) return -hal::hil::kErrorNoSuchDevice;
  if (const t_error link = faults_.link_error(now); link != 0) return link;
  if (count > 0 && channels == nullptr) return -errors::kMissingOtherOutputs;
  if (count > 0 && values == nullptr) return -errors::kMissingOtherOutputBuffer;
  JointChannel c;
  for (t_uint32 k = 0; k < count; ++k) {
    if (!decode_other_output(channels[k], settings_.current_channels, c)) return -errors::kInvalidOtherOutputChannel;
    if (!std::isfinite(values[k])) return -errors::kInvalidArgument;
  }
  for (t_uint32 k = 0; k < count; ++k) {
    decode_other_output(channels[k], settings_.current_channels, c);
    // A channel of another mode's drive: accepted, and no effect on the joint.
    if (arm_->drive(c.joint) == c.drive) arm_->command(c.joint, values[k]);
  }
  return 0;
}

t_error FakeBoard::error_message(t_error error, char* buffer, std::size_t size) const noexcept {
  const t_error number = error < 0 ? -error : error;
  const bool has_reason = reason_number_ != 0 && number == reason_number_;
  return errors::write_message(error, has_reason ? reason_.c_str() : nullptr, buffer, size);
}

t_error FakeBoard::inject(const char* spec) {
  if (spec == nullptr) return refuse(errors::kInvalidArgument, "fake_hil_inject: the specification is null");
  try {
    faults_.add(spec, time_s());
  } catch (const std::runtime_error& e) {
    return refuse(errors::kInvalidArgument, std::string("fake_hil_inject: ") + e.what());
  }
  return 0;
}

void FakeBoard::reset() noexcept {
  arm_.reset();
  faults_.clear();
  settings_ = FakeSettings{};
  held_ = ServoSample{};
  open_slot_ = -1;  // next_slot_ alternates on: a handle from before the reset stays invalid
  ticks_ = 0;
  reads_ = 0;
  writes_ = 0;
  reason_number_ = 0;
  reason_.clear();
}

double FakeBoard::time_s() const noexcept {
  return arm_ == nullptr ? 0.0 : static_cast<double>(ticks_) * settings_.period_s;
}

double FakeBoard::true_position(int joint) const noexcept {
  return has_joint(joint) ? arm_->true_position(joint) : kNotANumber;
}

double FakeBoard::true_velocity(int joint) const noexcept {
  return has_joint(joint) ? arm_->true_velocity(joint) : kNotANumber;
}

double FakeBoard::current_a(int joint) const noexcept {
  return has_joint(joint) ? arm_->current_a(joint) : kNotANumber;
}

int FakeBoard::mode(int joint) const noexcept {
  if (!has_joint(joint)) return -1;
  switch (arm_->drive(joint)) {
    case Drive::Position: return kPositionMode;
    case Drive::Pwm: return kPwmMode;
    case Drive::Current: return settings_.current_mode;
  }
  return -1;
}

}  // namespace qarm::fake_hil

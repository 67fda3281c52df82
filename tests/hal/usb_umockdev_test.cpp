// The real libusb code path against the device emulator: a umockdev testbed holds a USB
// device with our VID/PID and descriptors, and an ioctl handler plays its usbfs node, handing
// every bulk URB to the emulator. libusb enumerates it, claims it and does real transfers.
// Run under umockdev-wrapper (the test's launcher in CMake).

#include <gtest/gtest.h>
#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <mutex>

#include "daemon_test_support.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/daemon/backends/hardware_check.hpp"
#include "qarm/hal/libusb_transport.hpp"
#include "qarm/hal/qflex_driver.hpp"
#include "qarm/sim_backend/qflex_device_emulator.hpp"
#include "test_paths.hpp"

namespace qarm::test {
namespace {

// Device descriptor (VID 1209, PID 0001), one configuration, one vendor interface with bulk
// OUT 0x01 and bulk IN 0x81 of 512 bytes.
constexpr const char* kDescriptors =
    "120100020000004009120100000100000001"  // device: USB 2.0, VID 1209, PID 0001
    "090220000101008032"                    // configuration: 32 bytes in all, 1 interface
    "0904000002ff000000"                    // interface 0: 2 endpoints, class 0xFF
    "07050102000200"                        // endpoint 0x01: bulk OUT, 512 bytes
    "07058102000200";                       // endpoint 0x81: bulk IN, 512 bytes

// Plays the usbfs node: URBs to and from the emulator, with the device's time from `now_us`.
// umockdev calls the handler on a thread of its own, so the emulator lives inside the player
// and every access to it, the handler's and the test's, holds the player's lock.
class UsbfsPlayer {
 public:
  UsbfsPlayer(sim::SimulatedPlant& plant, const controller::RobotModel& robot, std::function<std::int64_t()> now_us)
      : device_(plant, robot), now_us_(std::move(now_us)), handler_(umockdev_ioctl_base_new()) {
    g_signal_connect(handler_, "handle-ioctl", G_CALLBACK(&UsbfsPlayer::on_ioctl), this);
  }
  ~UsbfsPlayer() {
    for (auto* list : {&ready_, &flying_, &discarded_}) {
      for (Urb& u : *list) release(u);
    }
    g_object_unref(handler_);
  }
  UsbfsPlayer(const UsbfsPlayer&) = delete;
  UsbfsPlayer& operator=(const UsbfsPlayer&) = delete;

  /// The emulator, locked against the handler thread for as long as the returned object lives.
  class LockedDevice {
   public:
    LockedDevice(sim::QflexDeviceEmulator& device, std::mutex& mutex) : lock_(mutex), device_(device) {}
    sim::QflexDeviceEmulator* operator->() const { return &device_; }

   private:
    std::unique_lock<std::mutex> lock_;
    sim::QflexDeviceEmulator& device_;
  };
  [[nodiscard]] LockedDevice device() { return {device_, mutex_}; }

  [[nodiscard]] UMockdevIoctlBase* handler() const { return handler_; }
  [[nodiscard]] long transfers() {
    const std::lock_guard<std::mutex> lock(mutex_);
    return transfers_;
  }

 private:
  struct Urb {
    UMockdevIoctlData* urb = nullptr;
    UMockdevIoctlData* buffer = nullptr;
    int status = 0;
    int actual_length = 0;
  };

  static void release(Urb& u) {
    umockdev_ioctl_data_unref(u.buffer);
    umockdev_ioctl_data_unref(u.urb);
  }

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<UsbfsPlayer*>(self)->handle(client) ? TRUE : FALSE;
  }

  bool handle(UMockdevIoctlClient* client) {
    const std::lock_guard<std::mutex> lock(mutex_);
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
        const guint32 caps = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                             USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        std::memcpy(d->data, &caps, sizeof(caps));
        umockdev_ioctl_client_complete(client, 0, 0);
        umockdev_ioctl_data_unref(d);
        return true;
      }
      case USBDEVFS_GETDRIVER:
      case USBDEVFS_IOCTL:                                    // the disconnect libusb tries before claiming
        umockdev_ioctl_client_complete(client, -1, ENODATA);  // no kernel driver to detach
        return true;
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP:
      case USBDEVFS_SETINTERFACE: umockdev_ioctl_client_complete(client, 0, 0); return true;
      case USBDEVFS_SUBMITURB: return submit(client, arg);
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: return reap(client, arg);
      case USBDEVFS_DISCARDURB: {
        void* client_urb = nullptr;
        std::memcpy(&client_urb, arg->data, sizeof(client_urb));
        const auto addr = reinterpret_cast<gulong>(client_urb);
        for (auto it = flying_.begin(); it != flying_.end(); ++it) {
          if (it->urb->client_addr == addr) {
            it->status = -ENOENT;
            discarded_.push_back(*it);
            flying_.erase(it);
            umockdev_ioctl_client_complete(client, 0, 0);
            return true;
          }
        }
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return true;
      }
      default: return false;
    }
  }

  bool submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    if (!device_.connected()) {
      umockdev_ioctl_client_complete(client, -1, ENODEV);
      return true;
    }
    Urb u;
    u.urb = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
    auto* urb = reinterpret_cast<usbdevfs_urb*>(u.urb->data);
    if (urb->type != USBDEVFS_URB_TYPE_BULK) {
      umockdev_ioctl_data_unref(u.urb);
      return false;
    }
    u.buffer = umockdev_ioctl_data_resolve(u.urb, G_STRUCT_OFFSET(usbdevfs_urb, buffer),
                                           static_cast<gsize>(urb->buffer_length), nullptr);
    auto* bytes = u.buffer->data;
    const std::size_t length = static_cast<std::size_t>(urb->buffer_length);
    ++transfers_;
    hal::TransferStatus status;
    std::size_t received = 0;
    if ((urb->endpoint & 0x80) == 0) {
      status = device_.host_sends({bytes, length}, now_us_());
      received = length;
    } else if (device_.delay_us() > 0) {
      status = hal::TransferStatus::Timeout;
    } else {
      status = device_.host_receives({bytes, length}, received, now_us_());
    }
    if (status == hal::TransferStatus::Disconnected) {
      release(u);
      umockdev_ioctl_client_complete(client, -1, ENODEV);
      return true;
    }
    if (status == hal::TransferStatus::Timeout) {
      flying_.push_back(u);  // never completes; libusb discards it at its timeout
    } else {
      u.status = status == hal::TransferStatus::Stall ? -EPIPE : (status == hal::TransferStatus::Ok ? 0 : -EIO);
      u.actual_length = status == hal::TransferStatus::Ok ? static_cast<int>(received) : 0;
      ready_.push_back(u);
    }
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }

  bool reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    std::deque<Urb>* from = !discarded_.empty() ? &discarded_ : (!ready_.empty() ? &ready_ : nullptr);
    if (from == nullptr) {
      umockdev_ioctl_client_complete(client, -1, EAGAIN);
      return true;
    }
    Urb u = from->front();
    from->pop_front();
    auto* urb = reinterpret_cast<usbdevfs_urb*>(u.urb->data);
    urb->status = u.status;
    urb->actual_length = u.actual_length;
    UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
    umockdev_ioctl_data_set_ptr(ptr, 0, u.urb);
    umockdev_ioctl_client_complete(client, 0, 0);
    umockdev_ioctl_data_unref(ptr);
    release(u);
    return true;
  }

  sim::QflexDeviceEmulator device_;  // guarded by mutex_
  std::function<std::int64_t()> now_us_;
  UMockdevIoctlBase* handler_;
  std::mutex mutex_;
  std::deque<Urb> ready_, flying_, discarded_;  // guarded by mutex_
  long transfers_ = 0;                          // guarded by mutex_
};

class UsbThroughUmockdev : public ::testing::Test {
 protected:
  UsbThroughUmockdev()
      : config_(daemon_config(10.0)),
        plant_(config_.scenario.robot, config_.scenario.plant, s2(config_)),
        player_(plant_, config_.scenario.robot, [this] { return clock_.now_ns() / 1000; }),
        testbed_(umockdev_testbed_new()) {
    umockdev_testbed_attach_ioctl(testbed_, "/dev/bus/usb/001/002", player_.handler(), nullptr);
    const std::string device =
        std::string(
            "P: /devices/usb1/1-1\nN: bus/usb/001/002\nE: SUBSYSTEM=usb\nE: DRIVER=usb\n"
            "E: BUSNUM=001\nE: DEVNUM=002\nE: DEVNAME=/dev/bus/usb/001/002\nE: DEVTYPE=usb_device\n"
            "A: bConfigurationValue=1\\n\nA: busnum=1\\n\nA: devnum=2\\n\nA: speed=480\\n\n"
            "H: descriptors=") +
        kDescriptors + "\n";
    umockdev_testbed_add_from_string(testbed_, device.c_str(), nullptr);
  }
  ~UsbThroughUmockdev() override { g_object_unref(testbed_); }

  // umockdev carries each URB over a socket to the handler thread: not real time, and slower
  // still under a sanitizer on a busy machine, so the transfers get a second, not the 1 ms the
  // arm's configuration allows. A timeout here is a URB the device never completes, whatever
  // the limit.
  static hal::QflexDriverOptions options() {
    hal::QflexDriverOptions o;
    o.transfer_timeout_ms = 1000;
    o.handshake_timeout_ms = 1000;
    return o;
  }

  static const controller::JointState& s2(config::DaemonConfig& c) {
    c.scenario.initial.position[1] = 0.1;
    c.scenario.initial.position[2] = 0.1;
    return c.scenario.initial;
  }

  config::DaemonConfig config_;
  daemon::loop::VirtualClock clock_;
  sim::SimulatedPlant plant_;
  UsbfsPlayer player_;
  UMockdevTestbed* testbed_;
};

TEST_F(UsbThroughUmockdev, LibusbEnumeratesClaimsAndShakesHands) {
  ASSERT_TRUE(umockdev_in_mock_environment()) << "run under umockdev-wrapper";
  hal::LibusbTransport transport({});
  ASSERT_TRUE(transport.open()) << transport.last_error();
  hal::QflexDriver driver(transport, config_.scenario.robot, options());
  driver.connect();
  EXPECT_EQ(std::string(driver.device().serial.data()), "QARM-EMU-0001");
  controller::JointState s;
  s.set_zero(4);
  EXPECT_EQ(driver.read(s), hal::HalStatus::Ok);
  EXPECT_NEAR(s.position[1], 0.1, 1e-3);
  EXPECT_GE(player_.transfers(), 5);
}

TEST_F(UsbThroughUmockdev, TimeoutStallAndUnplugMapToDriverFaults) {
  hal::LibusbTransport transport({});
  ASSERT_TRUE(transport.open()) << transport.last_error();
  hal::QflexDriver driver(transport, config_.scenario.robot, options());
  driver.connect();
  controller::JointState s;
  s.set_zero(4);
  player_.device()->set_delay_us(10'000);
  EXPECT_EQ(driver.read(s), hal::HalStatus::Timeout);
  player_.device()->set_delay_us(0);
  EXPECT_EQ(driver.read(s), hal::HalStatus::Ok);
  player_.device()->set_stalled(true);
  EXPECT_EQ(driver.read(s), hal::HalStatus::DeviceFault);
  EXPECT_EQ(driver.counters().stalls, 1);
  player_.device()->set_stalled(false);
  EXPECT_EQ(driver.read(s), hal::HalStatus::Ok);
  player_.device()->set_connected(false);
  EXPECT_EQ(driver.read(s), hal::HalStatus::Disconnected);
  EXPECT_FALSE(driver.reconnect());
  player_.device()->set_connected(true);
  EXPECT_TRUE(driver.reconnect()) << driver.last_error();
  EXPECT_FALSE(driver.enabled());
  EXPECT_EQ(driver.read(s), hal::HalStatus::Ok);
}

TEST_F(UsbThroughUmockdev, CheckHardwareReadsTheDeviceWithTheTorqueOff) {
  hal::LibusbTransport transport({});
  ASSERT_TRUE(transport.open()) << transport.last_error();
  hal::QflexDriver driver(transport, config_.scenario.robot, options());
  driver.connect();
  const daemon::backends::HardwareCheck check =
      daemon::backends::check_hardware(driver, "USB device 1209:0001", config_, 5, 0.0);
  EXPECT_TRUE(check.device_ok) << check.report;
  EXPECT_TRUE(check.readings_ok) << check.report;
  EXPECT_NE(check.report.find("serial QARM-EMU-0001"), std::string::npos) << check.report;
  EXPECT_NE(check.report.find("30.0"), std::string::npos) << "the emulator's temperatures: " << check.report;
  EXPECT_FALSE(player_.device()->torque_enabled());
  // Unplugged: the check names the failed read.
  player_.device()->set_connected(false);
  const daemon::backends::HardwareCheck gone =
      daemon::backends::check_hardware(driver, "USB device 1209:0001", config_, 2, 0.0);
  EXPECT_FALSE(gone.device_ok);
  EXPECT_NE(gone.report.find("disconnected"), std::string::npos) << gone.report;
}

TEST_F(UsbThroughUmockdev, QarmdRunsTenSecondsOfS2ThroughLibusb) {
  hal::LibusbTransport transport({});
  ASSERT_TRUE(transport.open()) << transport.last_error();
  hal::QflexDriver driver(transport, config_.scenario.robot, options());
  driver.connect();
  daemon::service::Daemon d(config_, driver, clock_, nullptr, quiet_options(config_));
  d.start();
  const daemon::service::DaemonResult r = d.join();
  EXPECT_FALSE(r.fault) << r.summary["fault"].dump();
  EXPECT_EQ(r.cycles, 5000);
  for (const auto& j : r.summary["joints"]) EXPECT_EQ(j["envelope_violations_after_tp"], 0) << j.dump();
  EXPECT_EQ(driver.counters().timeouts, 0);
  EXPECT_EQ(player_.device()->counters().watchdog_trips, 0);
}

}  // namespace
}  // namespace qarm::test

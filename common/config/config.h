#pragma once
/// @file
/// The project's YAML configuration (deploy/config/segway.yaml): parsing and validation.
/// Unknown keys and impossible values are refused with a ConfigError naming the key; nothing
/// falls back to a default silently.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/controller_spec.h"
#include "model/segway_model.h"
#include "sim/simulator.h"

namespace YAML {
class Node;
}

namespace segway::config {

/// A configuration problem; what() names the key (dotted path) and the rule.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string key, const std::string& message)
      : std::runtime_error(key + ": " + message), key_(std::move(key)) {}
  const std::string& key() const { return key_; }

 private:
  std::string key_;
};

/// The controller section is the law factory's own plain-data spec (control/controller_spec.h).
using ControllerConfig = segway::ControllerSpec;

struct LoopConfig {
  int period_us = 1000;          ///< control period
  int deadline_us = 3000;        ///< DDS deadline (≥ period + 1 ms, see README)
  int command_timeout_us = 3000; ///< a command answering an older state than this is stale
  double max_command_v = 1000.0; ///< |u| beyond this is not a voltage but a fault: rejected
  std::vector<std::uint32_t> controllers = {1};  ///< controller ids by priority, the primary first
  int failback_states = 500;     ///< consecutive answers before a higher-priority controller takes back command
  int cpu_dma_latency_us = -1;   ///< PM QoS request while the loop runs (/dev/cpu_dma_latency); -1: none
};

/// How long a peer of the loop counts as alive (answering, publishing) after its last sample:
/// three periods, and 2 ms for the deadline timer's whole-ms truncation (Fast DDS 2.9.1).
constexpr std::int64_t alive_window_ns(std::int64_t period_ns) { return 3 * period_ns + 2000000; }

/// How the controller service runs its law (not the law itself: that is ControllerSpec).
struct ControllerServiceConfig {
  std::string dispatch = "listener";  ///< listener: on Fast DDS's receive thread (the faster); waitset: on a thread it owns
  int spin_us = 0;                   ///< waitset: poll this long either side of the next state's due time (0: block)
};

struct SupervisorConfig {
  double margin_degraded = 0.8;  ///< controllability margin at which RUN becomes DEGRADED
  double margin_safe_stop = 1.0; ///< margin at which the state cannot be recovered: SAFE_STOP
  int command_loss_safe_stop_ms = 500;  ///< no valid command this long: SAFE_STOP
  int status_period_us = 10000;  ///< SafetyStatus publication period
  /// Beyond margin_safe_stop, SAFE_STOP only when full voltage cannot bring the margin back
  /// below 0.95 within this time on the nonlinear model (0: the linear strip alone decides).
  int recovery_horizon_ms = 1000;
  /// The plant is not its model: the full-voltage test also tries the plants at the corners of
  /// ±this relative error on c_u, c_v, m2 and l, and stops only when none recovers (0: the
  /// config's model alone).
  double model_uncertainty = 0.05;
};

struct DdsConfig {
  int domain = 0;
  std::string qos_file = "../qos/segway_qos.xml";  ///< relative: to the config file's folder
  std::string profile = "default";  ///< QoS/transport profile family in qos_file
  /// true: data-sharing where the family's QoS allow. Off by default: in Fast DDS 2.9.1 a
  /// process killed while its data-sharing reader holds its notification lock makes Fast DDS
  /// throw in the writer's process, which ends it (docs/faults.md, "A killed reader")
  bool data_sharing = false;
  /// true: under SCHED_FIFO, Fast DDS's own threads at normal scheduling and only those that
  /// deliver the loop's samples real-time (rt::HousekeepingScope; plant and controller)
  bool housekeeping_normal = false;
  /// true: the loop's topics and types under ROS 2's names ("rt/segway/state",
  /// "segway::msg::dds_::PlantState_"), so ROS 2 tools on the domain see them; false: the
  /// project's own ("segway/state", "segway::msg::PlantState"). Every participant of a loop
  /// must agree.
  bool ros2_naming = false;
  /// This host's IPv4 address: the UDP transports bind to it and announce it (metatraffic and
  /// user data). Empty: the profile's own (127.0.0.1 for the udp family).
  std::string address;
  /// Initial peers (IPv4 addresses; Fast DDS tries the well-known ports of each). Empty: the
  /// profile's own. One list for every host of a deployment is fine (a host may list itself).
  std::vector<std::string> peers;
  /// Fast DDS discovery servers instead of initial peers, as ROS_DISCOVERY_SERVER writes them:
  /// "A:PORT" or "A:PORT;B:PORT" (server i runs `fastdds discovery -i i -l A -p PORT`).
  /// Empty: discovery by the profile's (or dds.peers') initial peers.
  std::string discovery_server;
  /// DDS Security: the PKI folder of deploy/security/make-pki.sh (relative: to the config
  /// file's folder). Empty: no security.
  std::string security_pki;
  /// Which identity of the PKI this service uses (its folder in security_pki). Empty: the
  /// service's own, plant, controller or supervisor.
  std::string security_identity;
};

/// The serial motor-board backend (docs/hardware.md).
struct SerialConfig {
  std::string device;              ///< tty of the board (required with backend serial)
  int baud = 921600;               ///< line rate: a sensor frame each period must fit
  int watchdog_ms = 20;            ///< the board turns the motor off after this long without a valid command
  int handshake_timeout_ms = 1000; ///< the board must answer HELLO within this
  int frame_timeout_periods = 5;   ///< no sensor frame for this many periods: backend fault (a hang-up is one at once)
  double rate_bandwidth_hz = 50;   ///< encoder rate estimator (tracking loop) bandwidth
};

/// What the plant service drives: the simulation or a motor board.
struct BackendConfig {
  std::string backend = "simulated";  ///< simulated | serial
  SerialConfig serial;
};

struct SegwayConfig {
  SegwayParams plant;
  BackendConfig plant_io;  ///< plant.backend, plant.serial.*
  ControllerConfig controller;
  ControllerServiceConfig controller_service;  ///< controller.dispatch
  SimulatorOptions simulation;
  Vector6 initial_state = Vector6::Zero();  ///< [rad, rad/s]
  LoopConfig loop;
  SupervisorConfig supervisor;
  DdsConfig dds;
};

/// One declared key, as the docs and segway-config show it. Every key is declared once, in
/// the table of config.cpp; the reader, the unknown-key refusal, the refusal messages and
/// docs/config.md all come from that table.
struct KeyInfo {
  std::string path;           ///< dotted YAML path, e.g. "plant.spring.damping"
  std::string type;           ///< number | integer | bool | string | list of 6 numbers | list of poles
  std::string units;          ///< empty when dimensionless
  std::string default_value;  ///< the default as YAML text (from the structs' initialisers)
  std::string rule;           ///< the per-key rule, e.g. ">= 0", "in (0, 1)"; empty: none
  std::string doc;            ///< one line
};

/// A rule that involves more than one key, checked after the per-key rules.
struct CrossRuleInfo {
  std::string key;   ///< the key its refusal names
  std::string rule;  ///< as the refusal and the docs show it
};

/// Every key the configuration accepts, in declaration order.
std::vector<KeyInfo> declared_keys();

/// The rules across keys, in the order they are checked.
std::vector<CrossRuleInfo> cross_key_rules();

/// The model and loop configuration every service must share, as canonical text: one
/// "key=value" line per declared key of plant.* (the model: what the plant integrates, what
/// the controller and the supervisor linearise; not plant.backend, plant.serial.*, or the
/// nameplate, which is already in plant.motor.*) and loop.*, in declaration order, each value
/// in its shortest exact text.
std::string model_digest_text(const SegwayConfig& c);

/// 64-bit FNV-1a of model_digest_text(): what each service announces (PlantState,
/// VoltageCommand and SafetyStatus .config_digest), so that a plant can refuse a controller,
/// and the supervisor name a service, that loaded another model. Never 0 (0 on the wire means
/// "not announced").
std::uint64_t model_digest(const SegwayConfig& c);

/// As 16 lowercase hex digits.
std::string digest_hex(std::uint64_t d);

/// "a.b.c=value" on a YAML tree: sets root[a][b][c] to the value parsed as YAML (1e3, true,
/// [1, 2]), making the maps on the way. @throws ConfigError when a key on the path is no map.
void apply_override(YAML::Node& root, const std::string& assignment);

/// Loads the file, applies "dotted.key=value" overrides (applied on the YAML tree before
/// validation, so they obey the same rules), validates everything. A relative dds.qos_file
/// is taken relative to the config file's folder.
/// @throws ConfigError
SegwayConfig load_config(const std::string& path, const std::vector<std::string>& overrides = {});

/// The same from YAML text (for tests and for the --set of the tools).
SegwayConfig parse_config(const std::string& yaml_text, const std::vector<std::string>& overrides = {});

/// The physics of a plant that differs from the model every service keeps (`--plant-set` of
/// segway-plant and segway-analysis): the file with `overrides`, then `plant_overrides` on top,
/// and only its `plant` section. Each plant override must be a model key, `plant.*` but not
/// `plant.backend` or `plant.serial.*`; another is refused naming it.
/// @throws std::invalid_argument (a key that is no model key), ConfigError (a bad value)
SegwayParams load_plant_overrides(const std::string& path, const std::vector<std::string>& overrides,
                                  const std::vector<std::string>& plant_overrides);

}  // namespace segway::config

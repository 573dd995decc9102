// The controller's control path allocates nothing: the control step (validate, compute,
// fill the command) and, after warm-up, the DDS write of the command.
#include <gtest/gtest.h>

#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <thread>

#include "alloc_counter.h"
#include "domains.h"
#include "proc_tasks.h"
#include "timed.h"
#include "control/law_factory.h"
#include "controller_node.h"
#include "plant_node.h"
#include "simulated_plant.h"
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "config/config.h"
#include "dds/participant.h"
#include "rt/thread.h"
#include "timing/periodic.h"
#include <nlohmann/json.hpp>

using namespace segway;
namespace sd = segway::dds;

namespace {
/// Without this, Fast DDS hands samples between entities of one process directly; the tests
/// want the transport path the services use between processes.
void no_intraprocess_shortcut() {
  eprosima::fastrtps::LibrarySettingsAttributes library;
  library.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(library);
}
/// The control path's threads allocate nothing: asserted in the release and ASan builds.
/// Under ThreadSanitizer the slowed loop misses DDS deadlines, and Fast DDS's own handling
/// of that on the same thread allocated once in some runs: reported there, not asserted.
void expect_no_watched_allocations() {
#if defined(__SANITIZE_THREAD__)
  std::printf("allocations on the watched thread under TSan: %zu\n", test::watched_allocations());
#else
  EXPECT_EQ(test::watched_allocations(), 0u);
#endif
}
}  // namespace

TEST(ControlPath, ControlStepWithTheDriveAnswersAsTheLawAtRestTracksASetpointAndAllocatesNothing) {
  const SegwayModel m{SegwayParams{}};
  const auto saturated = make_control_law(m, {});  // maxdoa, saturated
  const auto unsaturated = make_control_law(m, {.saturate = false});
  controller::DriveInput drive(m.params(), {.setpoint_timeout_ms = 50}, 1.2);
  controller::ControlStep step(*unsaturated, 3, 0, nullptr, &drive, m.params().motor.u0, true);
  msg::PlantState s;
  s.plant_epoch(99);
  s.phi() = {0.01, 0.2, -0.2};
  s.omega() = {6.0, 0.0, 0.0};
  msg::VoltageCommand c;
  // No setpoint: the law at rest, bit for bit.
  for (int i = 0; i < 50; ++i) {
    s.seq(std::uint64_t(i));
    s.sim_time(1e-3 * i);
    s.phi()[1] = 0.2 * std::cos(0.1 * i);
    ASSERT_TRUE(step(s, c));
    ASSERT_EQ(c.voltage(), saturated->voltage((Vector6() << 0.01, s.phi()[1], -0.2, 6.0, 0.0, 0.0).finished())) << i;
    ASSERT_EQ(c.reference_speed(), 0.0);
  }
  // A setpoint: the reference moves toward it; the control path allocates nothing.
  msg::DriveSetpoint sp;
  sp.mode(msg::DRIVE_SPEED);
  sp.speed(1.0);
  ASSERT_TRUE(drive.offer(sp, timing::monotonic_ns() + 10'000'000'000LL));  // fresh for the whole loop below
  {
    test::AllocationCounter counter;
    for (int i = 50; i < 1050; ++i) {
      s.seq(std::uint64_t(i));
      s.sim_time(1e-3 * i);
      ASSERT_TRUE(step(s, c));
    }
    EXPECT_EQ(counter.count(), 0u);
  }
  EXPECT_GT(c.reference_speed(), 0.2);
  EXPECT_TRUE(drive.driving());
  // Refused setpoints change nothing and are counted.
  sp.mode(7);
  EXPECT_FALSE(drive.offer(sp, timing::monotonic_ns()));
  sp.mode(msg::DRIVE_SPEED);
  sp.speed(std::numeric_limits<double>::infinity());
  EXPECT_FALSE(drive.offer(sp, timing::monotonic_ns()));
  EXPECT_EQ(drive.rejected(), 2u);
  EXPECT_EQ(drive.setpoints(), 1u);
  // A setpoint older than the timeout: lost once, the reference slows (never jumps to 0).
  sp.speed(1.0);
  ASSERT_TRUE(drive.offer(sp, timing::monotonic_ns() - 1'000'000'000LL));
  const double before = c.reference_speed();
  s.seq(1050);
  s.sim_time(1.050);
  ASSERT_TRUE(step(s, c));
  EXPECT_EQ(drive.losses(), 1u);
  EXPECT_FALSE(drive.driving());
  EXPECT_NEAR(c.reference_speed(), before, 0.5 * 1e-3 + 1e-12) << "no jump: at most max_accel·dt from where it was";
  // A new plant run: the reference starts over at rest (no live setpoint).
  s.plant_epoch(100);
  s.seq(0);
  s.sim_time(0.0);
  ASSERT_TRUE(step(s, c));
  EXPECT_EQ(c.reference_speed(), 0.0);
  EXPECT_EQ(c.reference_position(), 0.0);
}

TEST(ControlPath, ControlStepAllocatesNothing) {
  const SegwayModel m{SegwayParams{}};
  const auto law = make_control_law(m, pole_placement_spec(2.0, true));
  controller::ControlStep step(*law, 7);
  msg::PlantState s;
  s.seq(41);
  s.stamp_ns(123456789);
  s.phi() = {0.01, 0.2, -0.2};
  s.omega() = {6.0, 0.0, 0.0};
  msg::VoltageCommand c;
  {
    test::AllocationCounter counter;
    for (int i = 0; i < 1000; ++i) ASSERT_TRUE(step(s, c));
    EXPECT_EQ(counter.count(), 0u);
  }
  EXPECT_EQ(c.state_seq(), 41u);
  EXPECT_EQ(c.state_stamp_ns(), 123456789);
  EXPECT_EQ(c.controller_id(), 7u);
  EXPECT_DOUBLE_EQ(c.voltage(), law->voltage((Vector6() << 0.01, 0.2, -0.2, 6.0, 0.0, 0.0).finished()));
  s.omega()[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(step(s, c)) << "a non-finite state is refused";
}

TEST(ControlPath, CommandWriteAllocatesNothingAfterWarmUp) {
  // No in-process shortcut: the write goes through the transport (shared memory or UDP), as
  // between the services.
  no_intraprocess_shortcut();
  sd::load_profiles(SEGWAY_SOURCE_DIR "/deploy/qos/segway_qos.xml");
  for (const std::string family : {"default", "udp"}) {
    // Listeners first: the participant calls them while it deletes its endpoints.
    sd::CountingWriterListener wl(sd::kCommandTopic, nullptr);
    sd::CountingReaderListener rl(sd::kCommandTopic, nullptr);
    sd::Participant p(91, family, "alloc-test");
    auto* topic = p.topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
    auto* writer = p.writer(topic, "command.writer", &wl, 3000000);
    auto* reader = p.reader(topic, "command.reader", &rl, 3000000);
    for (int i = 0; i < 200 && rl.counters.matched.load() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_GT(rl.counters.matched.load(), 0) << family;
    msg::VoltageCommand c;
    for (int i = 0; i < 200; ++i) {  // warm-up: lazily created resources
      c.command_seq(static_cast<std::uint64_t>(i));
      writer->write(&c);
    }
    // Each write counted on its own, and the next one only after the reader has this one: in
    // lock-step the transport never has a queue to overflow, so the writes counted are writes
    // that went through (paced freely, a loaded CI machine's shared-memory port was full and
    // the reader's last sample was a warm-up one, seq 156).
    std::size_t allocations = 0;
    int delivered = 0;
    msg::VoltageCommand got;
    sd::fdds::SampleInfo info;
    for (int i = 0; i < 1000; ++i) {
      const std::uint64_t seq = 1000u + static_cast<std::uint64_t>(i);
      c.command_seq(seq);
      {
        test::AllocationCounter counter;
        writer->write(&c);
        allocations += counter.count();
      }
      // Until this one (a warm-up sample still in flight is taken and passed over), or 250 ms.
      const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(250);
      while (std::chrono::steady_clock::now() < until &&
             reader->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 250000000)))
        if (reader->take_next_sample(&got, &info) == ReturnCode_t::RETCODE_OK && info.valid_data &&
            got.command_seq() >= seq) {
          delivered += got.command_seq() == seq;
          break;
        }
    }
    // Best effort, as the loop's commands are: a loss is the transport's, but not more than a few.
    EXPECT_GE(delivered, 990) << family << ": of 1000 commands written, each after the one before arrived";
    std::cout << family << ": " << allocations << " allocations in 1000 writes\n";
    RecordProperty(family + "_allocations_per_1000_writes", std::to_string(allocations));
    EXPECT_EQ(allocations, 0u) << family;
  }
}

TEST(ControlPath, PostingAnEventAllocatesNothingAndItIsWritten) {
  const std::string path = ::testing::TempDir() + "/segway_events_test.jsonl";
  std::remove(path.c_str());
  {
    logging::EventLog events("test", path);
    events.post("warm_up");
    {
      test::AllocationCounter counter;
      for (int i = 0; i < 100; ++i) events.post("deadline_missed", R"("topic":"segway/command","count":1)");
      EXPECT_EQ(counter.count(), 0u);
    }
    EXPECT_EQ(events.dropped(), 0u);
  }  // the destructor writes what is left
  std::ifstream in(path);
  int lines = 0;
  for (std::string line; std::getline(in, line); ++lines) {
    EXPECT_EQ(line.front(), '{');
    EXPECT_EQ(line.back(), '}');
    EXPECT_NE(line.find(R"("process":"test")"), std::string::npos) << line;
  }
  EXPECT_EQ(lines, 101);
}

namespace {
/// The real ControllerNode in this process (the shipped config and law: maxdoa) and a test
/// plant that feeds it states over shared memory and reads its commands.
struct ControllerAndTestPlant {
  config::SegwayConfig cfg;
  SegwayModel model;
  std::unique_ptr<ControlLaw> law;
  logging::EventLog events{"test", ""};
  std::unique_ptr<controller::ControllerNode> node;
  // Listeners before the participant: it calls them while it deletes its endpoints.
  sd::CountingWriterListener wl{sd::kStateTopic, nullptr};
  sd::CountingReaderListener rl{sd::kCommandTopic, nullptr};
  sd::CountingWriterListener spl{sd::kSetpointTopic, nullptr};
  std::unique_ptr<sd::Participant> plant;
  sd::fdds::DataWriter* writer = nullptr;
  sd::fdds::DataWriter* setpoint_writer = nullptr;  // with options.drive: a driver in the test plant's participant
  msg::PlantState s;
  msg::DriveSetpoint sp;

  ControllerAndTestPlant(int domain, const controller::ControllerOptions& options)
      : cfg(config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", {"dds.domain=" + std::to_string(domain)})),
        model(cfg.plant),
        law(make_control_law(model, cfg.controller)) {
    no_intraprocess_shortcut();
    node = std::make_unique<controller::ControllerNode>(cfg, *law, options, events);
    plant = std::make_unique<sd::Participant>(domain, cfg.dds.profile, "test-plant");
    auto* state_topic = plant->topic(sd::kStateTopic, sd::fdds::TypeSupport(new msg::PlantStatePubSubType()));
    auto* cmd_topic = plant->topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
    writer = plant->writer(state_topic, "state.writer", &wl, 3000000);
    plant->reader(cmd_topic, "command.reader", &rl, 3000000);
    if (options.drive) {
      auto* sp_topic = plant->topic(sd::kSetpointTopic, sd::fdds::TypeSupport(new msg::DriveSetpointPubSubType()));
      setpoint_writer = plant->writer(sp_topic, "setpoint.writer", &spl, 250000000);
      sp.mode(msg::DRIVE_SPEED);
      sp.speed(0.3);
      for (int i = 0; i < 300 && spl.counters.matched.load() == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (int i = 0; i < 300 && (wl.counters.matched.load() == 0 || rl.counters.matched.load() == 0); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    s.phi() = {0.0, 0.05, -0.04};
    s.omega() = {0.5, 0.0, 0.0};
  }
  ~ControllerAndTestPlant() {
    plant.reset();  // the test plant first, then the controller
    node.reset();
  }
  bool matched() const { return wl.counters.matched.load() > 0; }
  /// n states from seq `first`, one every `gap`, then 50 ms for the last answers.
  void publish(int n, std::uint64_t first, std::chrono::microseconds gap) { publish(n, first, gap, false); }
  /// n states from seq `first` in lock-step: each one after the controller answered the one
  /// before (or 250 ms went by), then `gap`. A state is never replaced unread, whatever the
  /// machine's load; returns the states left unanswered within 250 ms.
  int publish_lockstep(int n, std::uint64_t first, std::chrono::microseconds gap) { return publish(n, first, gap, true); }

 private:
  int publish(int n, std::uint64_t first, std::chrono::microseconds gap, bool lockstep) {
    int unanswered = 0;
    const auto base = node->counters().commands.load();
    for (int i = 0; i < n; ++i) {
      s.seq(first + static_cast<std::uint64_t>(i));
      s.stamp_ns(static_cast<std::int64_t>(first) + i + 1);
      // Plant time and a state that moves, so that a rider-online controller fits every period.
      s.sim_time(1e-3 * static_cast<double>(first + static_cast<std::uint64_t>(i)));
      s.phi()[1] = 0.05 * std::cos(0.01 * static_cast<double>(first + static_cast<std::uint64_t>(i)));
      s.applied_voltage(3.0);
      writer->write(&s);
      if (setpoint_writer && i % 10 == 0) {  // a setpoint beside every 10th state
        sp.seq(sp.seq() + 1);
        setpoint_writer->write(&sp);
      }
      if (lockstep) {
        const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(250);
        while (node->counters().commands.load() < base + static_cast<std::uint64_t>(i) + 1 &&
               std::chrono::steady_clock::now() < until)
          std::this_thread::sleep_for(std::chrono::microseconds(20));
        if (node->counters().commands.load() < base + static_cast<std::uint64_t>(i) + 1) ++unanswered;
      }
      std::this_thread::sleep_for(gap);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return unanswered;
  }
};

// After a warm-up, every allocation made by the thread that runs the controller's control
// path (its own WaitSet thread, or Fast DDS's listener thread) is counted.
void expect_control_thread_allocates_nothing(const std::string& dispatch, int domain, bool rider_online = false,
                                             bool driving = false) {
  const auto rider = rider_online ? std::make_unique<RiderOnline>(SegwayParams{}, ControllerSpec{}) : nullptr;
  const auto drive = driving ? std::make_unique<controller::DriveInput>(SegwayParams{}, DriveSpec{}, 1.2) : nullptr;
  ControllerAndTestPlant t(
      domain, {.dispatch = controller::parse_dispatch(dispatch), .rider = rider.get(), .drive = drive.get()});
  ASSERT_TRUE(t.matched());
  t.publish(300, 0, std::chrono::microseconds(500));
  const int tid = t.node->counters().control_thread_tid.load();
  ASSERT_NE(tid, 0) << "the controller saw no state";
  const auto commands_before = t.node->counters().commands.load();
  // In lock-step: each state is written after the answer to the one before, so none is
  // replaced unread whatever the machine's load. (Fast DDS 2.9 allocates on this thread when
  // a KEEP_LAST 1 sample is replaced before it is read, a state the controller never saw:
  // paced at 2 kHz on a loaded CI machine, 140 of 1000 were, with 21 allocations. That is
  // Fast DDS's, docs/performance.md "Allocation"; the controller's own path is what is tested.)
  test::watch_thread(tid);
  const int unanswered = t.publish_lockstep(1000, 300, std::chrono::microseconds(100));
  test::stop_watching();
  const auto answered = t.node->counters().commands.load() - commands_before;
  std::cout << dispatch << " control thread " << tid << ": " << test::watched_allocations()
            << " allocations while answering " << answered << " states\n";
  EXPECT_EQ(unanswered, 0) << "states the controller did not answer within 250 ms";
  EXPECT_EQ(answered, 1000u) << "of 1000 states, each written after the answer to the one before";
  expect_no_watched_allocations();
  EXPECT_NE(t.node->summary_json().find("\"dispatch\": \"" + dispatch + "\""), std::string::npos);
  if (rider) EXPECT_GT(rider->updates(), 900u) << "the rider was fitted on every consecutive state";
  if (drive) {
    EXPECT_GT(drive->setpoints(), 50u) << "setpoints arrived while the thread was watched";
    EXPECT_GT(drive->reference_speed(), 0.0) << "and the reference followed them";
  }
}

// The thread that runs the law gets the controller's priority and CPU in both modes: its own
// WaitSet thread sets itself up; in listener mode the controller adopts Fast DDS's delivering
// thread. Checked from outside that thread, in the kernel's own account (/proc).
void expect_law_thread_set_up(const std::string& dispatch, int domain) {
  const rt::ThreadSetup want{15, 0, false};
  unsigned probe = 0;
  std::thread([&] { probe = rt::apply_to_this_thread_noexcept(want); }).join();
  if (probe != 0) GTEST_SKIP() << "SCHED_FIFO or pinning to CPU 0 not permitted here";
  const controller::ControllerOptions options{.dispatch = controller::parse_dispatch(dispatch),
                                             .rt_priority = want.fifo_priority, .cpu = want.cpu,
                                             .lock_memory = false};  // not the whole test process
  ControllerAndTestPlant p(domain, options);
  ASSERT_TRUE(p.matched());
  EXPECT_EQ(p.publish_lockstep(50, 0, std::chrono::milliseconds(1)), 0) << "states unanswered within 250 ms";
  const controller::ControllerNode& node = *p.node;
  const int tid = node.counters().control_thread_tid.load();
  ASSERT_NE(tid, 0) << "the controller saw no state";
  EXPECT_EQ(node.counters().states.load(), 50u);
  const test::TaskSched t = test::task_sched(::getpid(), tid);
  EXPECT_EQ(t.policy, SCHED_FIFO) << "policy of the law's thread " << tid << " (" << t.name << ")";
  EXPECT_EQ(t.rt_priority, want.fifo_priority) << "rt_priority of the law's thread " << tid;
  EXPECT_EQ(t.cpus_allowed, "0");
  if (dispatch == "waitset") EXPECT_EQ(t.name, "control");
  EXPECT_EQ(node.thread_setup_failures(), "");
  const auto j = nlohmann::json::parse(node.summary_json());
  EXPECT_EQ(j["control_thread"]["policy"], "SCHED_FIFO");
  EXPECT_EQ(j["control_thread"]["priority"], want.fifo_priority);
  EXPECT_EQ(j["control_thread"]["allowed_cpus"], 1);
  if (dispatch == "listener") {
    // Adopting is not taking over: Fast DDS's other threads keep the scheduling they had.
    for (const auto& other : test::tasks_of())
      if (other.tid != tid) EXPECT_NE(other.rt_priority, want.fifo_priority) << "thread " << other.tid << " " << other.name;
  }
}
}  // namespace

TEST(ControlPath, ControllerWaitSetThreadRunsAtTheConfiguredPriorityAndCpu) { expect_law_thread_set_up("waitset", domains::kLawThreadWaitSet); }

TEST(ControlPath, ControllerListenerThreadIsAdoptedAtTheConfiguredPriorityAndCpu) {
  expect_law_thread_set_up("listener", domains::kLawThreadListener);
}

TEST(ControlPath, ControllerWaitSetThreadAllocatesNothing) { expect_control_thread_allocates_nothing("waitset", domains::kAllocWaitSet); }

TEST(ControlPath, ControllerListenerThreadAllocatesNothing) { expect_control_thread_allocates_nothing("listener", domains::kAllocListener); }

namespace {
/// The real PlantNode (SUNDIALS backend) and ControllerNode in this process, over shared
/// memory; the allocations of one of the plant's threads counted from 1 s to 2 s after start.
void expect_plant_thread_allocates_nothing(bool command_thread, int domain) {
  no_intraprocess_shortcut();
  auto cfg = config::load_config(SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml", {"dds.domain=" + std::to_string(domain)});
  const SegwayModel model(cfg.plant);
  const auto law = make_control_law(model, cfg.controller);  // the shipped law: maxdoa
  logging::EventLog events("test", "");
  controller::ControllerNode controller(cfg, *law, {}, events);
  plant::SimulatedPlant backend(model, cfg.simulation);
  plant::PlantNode node(cfg, backend, {.duration = 2.5}, events);
  std::atomic<int> loop_tid{0};
  int rc = -1;
  std::thread loop([&] {
    loop_tid = static_cast<int>(syscall(SYS_gettid));
    rc = node.run();
  });
  // Matching takes ~0.3 s, then the loop starts; count from 1.0 s to 2.0 s after start.
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const int tid = command_thread ? node.command_thread_tid() : loop_tid.load();
  ASSERT_NE(tid, 0) << "no command delivered yet";
  test::watch_thread(tid);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  test::stop_watching();
  const std::size_t allocations = test::watched_allocations();
  loop.join();
  EXPECT_EQ(rc, 0);
  // Where the thread waits says which transport delivered (UDP: __skb_wait_for_more_packets).
  std::string wchan;
  std::getline(std::ifstream("/proc/self/task/" + std::to_string(tid) + "/wchan"), wchan);
  std::cout << (command_thread ? "plant command thread " : "plant loop thread ") << tid << " (waits in " << wchan
            << "): " << allocations << " allocations in 1 s of the 1 kHz loop\n";
  EXPECT_EQ(allocations, 0u);
  // A rate: the release build's; under a sanitizer the loop only has to have run.
  EXPECT_GT(controller.counters().commands.load(), segway::test::kTimed ? 1500u : 100u) << "the loop really ran";
}
}  // namespace

TEST(ControlPath, PlantLoopThreadAllocatesNothing) { expect_plant_thread_allocates_nothing(false, domains::kAllocPlantLoop); }

// The commands reach the gate on the UDP receive thread (the command readers take no
// data-sharing and the default family has no shared-memory transport, whose receive thread
// allocated once per command: docs/faults.md): the command half of the control path.
TEST(ControlPath, PlantCommandThreadAllocatesNothing) { expect_plant_thread_allocates_nothing(true, domains::kAllocPlantCommand); }

// The rider online adds the fit and the scheduled law to every state: still nothing allocated.
TEST(ControlPath, ControllerWithTheRiderOnlineAllocatesNothing) { expect_control_thread_allocates_nothing("listener", domains::kAllocRiderOnline, true); }

// Driving: setpoints arrive on the same participant (in listener dispatch possibly on the
// thread that runs the law), and the reference moves on every state.
TEST(ControlPath, ControllerDrivingAllocatesNothing) { expect_control_thread_allocates_nothing("listener", domains::kAllocDriving, false, true); }

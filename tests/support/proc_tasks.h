#pragma once
/// @file
/// The kernel's own account of a process's threads (/proc/PID/task): name, scheduling policy,
/// real-time priority, allowed CPUs. For tests that check where the real-time work runs.

#include <sys/types.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace segway::test {

struct TaskSched {
  int tid = 0;
  std::string name;       ///< /proc/PID/task/TID/comm
  long policy = -1;       ///< 0 SCHED_OTHER, 1 SCHED_FIFO, ... (proc(5) stat field 41)
  long rt_priority = -1;  ///< stat field 40
  std::string cpus_allowed;  ///< Cpus_allowed_list from status
};

inline TaskSched task_sched(pid_t pid, int tid) {
  TaskSched t{.tid = tid};
  const std::string dir = "/proc/" + std::to_string(pid) + "/task/" + std::to_string(tid);
  std::ifstream comm(dir + "/comm");
  std::getline(comm, t.name);
  std::ifstream stat(dir + "/stat");
  const std::string all((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  if (const auto close = all.rfind(')'); close != std::string::npos && close + 2 < all.size()) {
    std::istringstream rest(all.substr(close + 2));  // field 3 on; the name may hold spaces
    std::string f;
    for (int i = 3; i <= 41 && rest >> f; ++i) {
      if (i == 40) t.rt_priority = std::stol(f);
      if (i == 41) t.policy = std::stol(f);
    }
  }
  std::ifstream status(dir + "/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("Cpus_allowed_list:", 0) == 0) t.cpus_allowed = line.substr(line.find_first_not_of(" \t", 18));
  return t;
}

/// Every thread of process `pid` (0: this process).
inline std::vector<TaskSched> tasks_of(pid_t pid = 0) {
  if (pid == 0) pid = ::getpid();
  std::vector<TaskSched> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec))
    out.push_back(task_sched(pid, std::stoi(e.path().filename().string())));
  return out;
}

}  // namespace segway::test

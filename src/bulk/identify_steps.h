#pragma once
/// \file identify_steps.h
/// Internal to cagemark_bulk: what the steps of Identifier::identify share — a suspect mesh's
/// search plan (identify_plan.cpp builds it) and its synchronisation queue (identify.cpp works
/// through them).
#include <chrono>
#include <cmath>
#include <deque>
#include <memory>
#include <vector>

#include "bulk/identify.h"

namespace cagemark {

namespace identify_detail {

/// Adds the wall time of its scope to one stage of an Identification.
class StageTimer {
 public:
  StageTimer(Identification& id, const char* stage)
      : ms_(id.stage_ms[stage]), t0_(std::chrono::steady_clock::now()) {}
  ~StageTimer() {
    ms_ +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0_).count();
  }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

 private:
  double& ms_;
  std::chrono::steady_clock::time_point t0_;
};

/// RMS difference of two equally long shape profiles.
inline double profile_distance(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d / static_cast<double>(a.size()));
}

}  // namespace identify_detail

/// One candidate group of a suspect mesh: its reference and, once computed, the correspondence.
struct Identifier::Try {
  const Group* group;
  std::shared_ptr<const ReferenceCage> ref;
  Correspondence c;
  /// Listed only as a sibling (same topology) of a budgeted candidate: decoded with the vertex
  /// map that candidate's registration found, never registered on its own.
  bool sibling_only = false;
  bool tried = false;  ///< c holds an attempt's answer (found or not)
};

/// A suspect mesh's search list by cost tier, cheapest first.
struct Identifier::MeshPlan {
  std::deque<Group> groups;  // a deque: Try::group stays valid when groups are added
  std::vector<Try> exact, same_topology, others;
  std::size_t presynced = 0;  // synchronisations run while planning (count towards max_sync)
};

/// The candidates of other tiers waiting for a synchronisation, those already synchronised (whose
/// cage their siblings share), and which waiting ones have been handled.
struct Identifier::SyncQueue {
  std::vector<Try*> need_sync;
  std::vector<const Try*> synced;
  std::vector<bool> done;
};

}  // namespace cagemark

#include "apps/lane_plan.h"

#include <algorithm>
#include <numeric>

#include "core/rng.h"

namespace gxl::app {

LanePlan plan_epoch(const std::vector<TrainingSession>& sessions, int64_t lanes, int64_t Q, uint64_t seed,
                    int64_t epoch) {
  std::vector<int> order(sessions.size());
  std::iota(order.begin(), order.end(), 0);
  Rng rng(splitmix64(seed) ^ splitmix64(uint64_t(epoch) + 0x51ull));
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[size_t(rng.next_u64() % i)]);
  LanePlan p;
  p.files.assign(size_t(lanes), {});
  std::vector<int64_t> load(size_t(lanes), 0);
  for (int f : order) {
    const int64_t segs = sessions[size_t(f)].frames / Q;
    if (segs == 0) continue;
    size_t best = size_t(std::min_element(load.begin(), load.end()) - load.begin());
    p.files[best].push_back(f);
    load[best] += segs;
  }
  p.steps = *std::max_element(load.begin(), load.end());
  return p;
}

LanePos lane_position(const LanePlan& p, const std::vector<TrainingSession>& sessions, int64_t lane, int64_t step,
                      int64_t Q) {
  int64_t k = step;
  for (int f : p.files[size_t(lane)]) {
    const int64_t segs = sessions[size_t(f)].frames / Q;
    if (k < segs) return {f, k, k == 0};
    k -= segs;
  }
  return {};
}

}  // namespace gxl::app

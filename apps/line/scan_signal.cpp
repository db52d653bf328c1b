#include "apps/line/scan_signal.hpp"

#include <algorithm>
#include <cassert>

namespace lscan::apps {

void ScanSignal::add(const calib::RobotSample& sample, std::int64_t arrival_ns) {
  assert(samples_.empty() || sample.t_ns > samples_.back().sample.t_ns);
  samples_.push_back({sample, sample.t_ns + offset_ns_, arrival_ns});
}

bool ScanSignal::covers(std::int64_t t_cam_ns) const {
  return ended_ || (!samples_.empty() && samples_.back().t_cam_ns >= t_cam_ns);
}

long ScanSignal::lastAtOrBefore(std::int64_t t_cam_ns) const {
  const auto it = std::upper_bound(
      samples_.begin(), samples_.end(), t_cam_ns,
      [](std::int64_t t, const Entry& e) { return t < e.t_cam_ns; });
  return static_cast<long>(it - samples_.begin()) - 1;
}

std::int32_t ScanSignal::scanAt(std::int64_t t_cam_ns) const {
  const long k = lastAtOrBefore(t_cam_ns);
  if (k < 0 || k + 1 >= static_cast<long>(samples_.size())) return calib::kNoScan;
  const std::int32_t id = samples_[static_cast<std::size_t>(k)].sample.scan_id;
  return samples_[static_cast<std::size_t>(k + 1)].sample.scan_id == id ? id : calib::kNoScan;
}

void ScanSignal::samplesOf(std::int32_t id, std::vector<calib::RobotSample>& out) const {
  out.clear();
  std::size_t first = samples_.size(), last = 0;
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    if (samples_[i].sample.scan_id != id) continue;
    first = std::min(first, i);
    last = i;
  }
  if (first == samples_.size()) return;
  if (first > 0) --first;
  if (last + 1 < samples_.size()) ++last;
  for (std::size_t i = first; i <= last; ++i) out.push_back(samples_[i].sample);
}

std::int64_t ScanSignal::endArrivalNs(std::int32_t id) const {
  bool seen = false;
  for (const Entry& e : samples_) {
    if (e.sample.scan_id == id) {
      seen = true;
    } else if (seen) {
      return e.arrival_ns;
    }
  }
  return -1;
}

void ScanSignal::forgetBefore(std::int64_t t_cam_ns) {
  const long k = lastAtOrBefore(t_cam_ns);
  if (k > 0) samples_.erase(samples_.begin(), samples_.begin() + k);
}

}  // namespace lscan::apps

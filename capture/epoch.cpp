// SPDX-License-Identifier: Apache-2.0
#include "capture/epoch.h"

#include <algorithm>
#include <cstring>

namespace rigcal::capture {

EpochAssembler::EpochAssembler(int camera_count) : slots_(static_cast<size_t>(camera_count)) {}

void EpochAssembler::Trigger(int64_t trigger_ns, int64_t tolerance_ns, int64_t period_ns) {
  for (Slot& s : slots_) s.filled = false;
  pending_ = true;
  trigger_ns_ = trigger_ns;
  tolerance_ns_ = tolerance_ns;
  period_ns_ = std::max<int64_t>(period_ns, 1);
  reference_ns_ = trigger_ns + tolerance_ns;
  attempts_ = 1;
}

void EpochAssembler::MoveWindow() {
  reference_ns_ += period_ns_;
  ++attempts_;
  for (Slot& s : slots_) {
    if (s.filled && std::abs(s.frame.timestamp_ns - reference_ns_) > tolerance_ns_)
      s.filled = false;
  }
}

bool EpochAssembler::Offer(int camera, uint32_t sequence, int64_t timestamp_ns,
                           const Format& format, std::span<const uint8_t> data) {
  if (!pending_) return false;
  Slot& slot = slots_[static_cast<size_t>(camera)];
  // A frame after the window means this camera has nothing in it: try the
  // next window (as often as needed to reach this frame).
  while (timestamp_ns > reference_ns_ + tolerance_ns_ && !slot.filled) MoveWindow();
  if (slot.filled || timestamp_ns < reference_ns_ - tolerance_ns_) return false;
  slot.filled = true;
  slot.frame.camera = camera;
  slot.frame.sequence = sequence;
  slot.frame.timestamp_ns = timestamp_ns;
  slot.frame.format = format;
  slot.frame.data.assign(data.begin(), data.end());
  return true;
}

void EpochAssembler::Discard(int camera) { slots_[static_cast<size_t>(camera)].filled = false; }

bool EpochAssembler::TryComplete(const std::vector<bool>& streaming, GrabbedEpoch* epoch) {
  if (!pending_) return false;
  int wanted = 0;
  for (size_t i = 0; i < slots_.size(); ++i) {
    if (!streaming[i]) continue;
    ++wanted;
    if (!slots_[i].filled) return false;
  }
  if (wanted == 0) return false;
  epoch->index = next_index_++;
  epoch->trigger_ns = trigger_ns_;
  epoch->reference_ns = reference_ns_;
  epoch->attempts = attempts_;
  epoch->missing.clear();
  // Frame storage circulates between the caller's epoch and the slots, so a
  // steady stream allocates nothing.
  size_t n = 0;
  int64_t earliest = INT64_MAX, latest = INT64_MIN;
  for (size_t i = 0; i < slots_.size(); ++i) {
    if (!streaming[i]) {
      epoch->missing.push_back(static_cast<int>(i));
      continue;
    }
    if (epoch->frames.size() <= n) epoch->frames.emplace_back();
    std::swap(epoch->frames[n], slots_[i].frame);
    slots_[i].filled = false;
    earliest = std::min(earliest, epoch->frames[n].timestamp_ns);
    latest = std::max(latest, epoch->frames[n].timestamp_ns);
    ++n;
  }
  epoch->frames.resize(n);
  epoch->spread_ns = latest - earliest;
  pending_ = false;
  return true;
}

}  // namespace rigcal::capture

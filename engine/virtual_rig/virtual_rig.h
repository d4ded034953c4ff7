// SPDX-License-Identifier: Apache-2.0
#pragma once
// The embedded default rig: mock V4L2 webcams (capture/mock) that see the
// simulated field (calib/sim). Each camera serves MJPEG renders of what it
// sees from the rig's current pose, through the same V4L2 calls a real
// webcam answers, so rigcald runs unchanged on it.
//
// The rig stands at the poses of the synthetic network (stations × headings
// of every batch) one after another; MoveToNextPose() is the operator
// carrying it on. Renders of a pose are made ahead, on a thread of their own,
// while the previous pose is being served.

#include <atomic>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "calib/field/field.h"
#include "calib/sim/renderer.h"
#include "calib/sim/scene.h"
#include "capture/frame_generator.h"
#include "capture/grabber.h"
#include "capture/mock/mock_v4l2.h"
#include "util/expected.h"

namespace rigcal::engine {

struct VirtualRigOptions {
  SceneOptions scene;
  RenderOptions render;
  int jpeg_quality = 90;
  // Poses served: the first `max_poses` epochs of the network (0 = all).
  int max_poses = 0;
  capture::MockV4l2Io::Clock clock = capture::MockV4l2Io::Clock::kRealTime;
  double fps = 30.0;

  Status Validate() const;
};

// The paper-like default: 8 cameras in a ring, 1920x1080, 2.5 µm, one batch
// of 3 stations x 4 headings in front of a three-wall field with a floor.
VirtualRigOptions DefaultVirtualRig();

// The default rig with `cameras` cameras of width x height pixels (the pixel
// pitch scaled so the field of view stays that of the 1920x1080 default),
// `poses` poses (stations of four headings) and a seed.
VirtualRigOptions ScaledVirtualRig(int cameras, int width, int height, int poses, uint64_t seed);

// One pose of the rig: the synthetic epoch it stands at.
struct Pose {
  size_t batch = 0;
  size_t epoch = 0;
};

// Serves, for camera i, the JPEG of camera i at the current pose.
class SimulatedRigGenerator final : public capture::FrameGenerator {
 public:
  SimulatedRigGenerator(std::shared_ptr<const SyntheticScene> scene, std::vector<Pose> poses,
                        RenderOptions render, int jpeg_quality);
  ~SimulatedRigGenerator() override;

  int64_t Generate(const capture::FrameRequest& request, std::span<uint8_t> buffer) override;

  // Moves on; false when the last pose was reached (the rig stays there).
  bool MoveToNextPose();
  size_t pose_index() const { return current_.load(); }
  size_t pose_count() const { return poses_.size(); }
  // Blocks until the current pose's renders are ready.
  Status WaitUntilReady();

 private:
  using PoseImages = std::vector<std::vector<uint8_t>>;  // JPEG per camera
  std::shared_future<Expected<PoseImages>> RenderAsync(size_t pose) const;
  const PoseImages* Images(size_t pose);

  std::shared_ptr<const SyntheticScene> scene_;
  std::vector<Pose> poses_;
  RenderOptions render_;
  int jpeg_quality_;
  std::atomic<size_t> current_{0};
  std::mutex mutex_;
  std::map<size_t, std::shared_future<Expected<PoseImages>>> renders_;
};

struct VirtualRig {
  std::shared_ptr<const SyntheticScene> scene;
  std::shared_ptr<SimulatedRigGenerator> generator;
  std::shared_ptr<capture::MockV4l2Io> io;
  std::vector<capture::CameraConfig> cameras;
  Field field;  // the surveyed field, what field.csv of the rig holds
};

Expected<VirtualRig> MakeVirtualRig(const VirtualRigOptions& options);

// The grabber over the virtual rig's mock devices; it keeps `rig.io` alive.
std::unique_ptr<capture::MultiCamera> MakeVirtualGrabber(const VirtualRig& rig);

}  // namespace rigcal::engine

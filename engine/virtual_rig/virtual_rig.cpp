// SPDX-License-Identifier: Apache-2.0
#include "engine/virtual_rig/virtual_rig.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <opencv2/core.hpp>
#include <thread>

#include "capture/luma.h"

namespace rigcal::engine {
namespace {

// Distinct noise for every camera and pose, the same on every run.
uint64_t RenderSeed(uint64_t scene_seed, const Pose& pose, size_t camera) {
  return scene_seed * 1'000'003ull + pose.batch * 10'007ull + pose.epoch * 101ull + camera;
}

// A MultiCamera over mock devices that owns the mock kernel it talks to.
class VirtualGrabber final : public capture::MultiCamera {
 public:
  VirtualGrabber(std::shared_ptr<capture::MockV4l2Io> io,
                 std::vector<capture::CameraConfig> cameras)
      : io_(std::move(io)), grabber_(*io_, std::move(cameras)) {}
  Status Start() override { return grabber_.Start(); }
  int GrabEpoch(capture::GrabbedEpoch* epoch, int64_t timeout_ns) override {
    return grabber_.GrabEpoch(epoch, timeout_ns);
  }
  void Service(int timeout_ms) override { grabber_.Service(timeout_ms); }
  void Stop() override { grabber_.Stop(); }
  int camera_count() const override { return grabber_.camera_count(); }
  std::vector<capture::CameraStats> Stats() const override { return grabber_.Stats(); }
  int64_t tolerance_ns() const override { return grabber_.tolerance_ns(); }

 private:
  std::shared_ptr<capture::MockV4l2Io> io_;
  capture::V4l2Grabber grabber_;
};

}  // namespace

Status VirtualRigOptions::Validate() const {
  if (Status st = scene.Validate(); !st.ok()) return st;
  if (Status st = render.Validate(); !st.ok()) return st;
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return MakeError(fmt::format("jpeg_quality {} is not in 1-100", jpeg_quality));
  }
  if (max_poses < 0) return MakeError("max_poses is negative");
  if (!(fps > 0.0 && fps <= 120.0)) return MakeError(fmt::format("fps {} is not in (0, 120]", fps));
  return OkStatus();
}

VirtualRigOptions DefaultVirtualRig() {
  VirtualRigOptions options;
  options.scene.network.num_batches = 1;
  options.scene.network.min_stations = 3;
  options.scene.network.max_stations = 3;
  options.scene.network.headings_per_station = 4;
  options.render.blur_sigma_px = 0.7;
  options.render.noise_sigma = 2.0;
  return options;
}

VirtualRigOptions ScaledVirtualRig(int cameras, int width, int height, int poses, uint64_t seed) {
  VirtualRigOptions options = DefaultVirtualRig();
  const ImageGeometry full = options.scene.rig.geometry;
  options.scene.rig.num_cameras = cameras;
  options.scene.rig.geometry = {width, height, full.pixel_size_mm * full.width / width};
  const int headings = options.scene.network.headings_per_station;
  const int stations = std::max(1, (poses + headings - 1) / headings);
  options.scene.network.min_stations = stations;
  options.scene.network.max_stations = stations;
  options.scene.seed = seed;
  options.max_poses = poses;
  return options;
}

SimulatedRigGenerator::SimulatedRigGenerator(std::shared_ptr<const SyntheticScene> scene,
                                             std::vector<Pose> poses, RenderOptions render,
                                             int jpeg_quality)
    : scene_(std::move(scene)),
      poses_(std::move(poses)),
      render_(render),
      jpeg_quality_(jpeg_quality) {
  std::lock_guard lock(mutex_);
  renders_[0] = RenderAsync(0);
  if (poses_.size() > 1) renders_[1] = RenderAsync(1);
}

SimulatedRigGenerator::~SimulatedRigGenerator() {
  for (auto& [pose, render] : renders_) render.wait();
}

std::shared_future<Expected<SimulatedRigGenerator::PoseImages>> SimulatedRigGenerator::RenderAsync(
    size_t pose_index) const {
  const auto scene = scene_;
  const Pose pose = poses_[pose_index];
  const RenderOptions render = render_;
  const int quality = jpeg_quality_;
  return std::async(std::launch::async,
                    [scene, pose, render, quality]() -> Expected<PoseImages> {
                      const size_t cameras = scene->rig.cameras.size();
                      // Cameras render in parallel; the machine's cores are the limit.
                      PoseImages images(cameras);
                      std::vector<std::string> errors(cameras);
                      std::vector<std::thread> jobs;
                      for (size_t c = 0; c < cameras; ++c) {
                        jobs.emplace_back([&, c] {
                          const SimCamera& camera = scene->rig.cameras[c];
                          auto image = RenderImage(
                              scene->field, camera, scene->WorldFromCam(pose.batch, pose.epoch, c),
                              render, RenderSeed(scene->options.seed, pose, c));
                          if (!image.ok()) {
                            errors[c] = image.error();
                            return;
                          }
                          const cv::Mat& m = *image;
                          auto jpeg = EncodeGreyJpeg(
                              {m.ptr<uint8_t>(0), m.total()}, static_cast<uint32_t>(m.cols),
                              static_cast<uint32_t>(m.rows), quality, JpegLayout::kYcbcr422);
                          if (!jpeg.ok()) {
                            errors[c] = jpeg.error();
                            return;
                          }
                          images[c] = std::move(*jpeg);
                        });
                      }
                      for (std::thread& t : jobs) t.join();
                      for (size_t c = 0; c < cameras; ++c) {
                        if (!errors[c].empty())
                          return MakeError(fmt::format("camera {}: {}", c, errors[c]));
                      }
                      return images;
                    })
      .share();
}

const SimulatedRigGenerator::PoseImages* SimulatedRigGenerator::Images(size_t pose) {
  std::lock_guard lock(mutex_);
  const auto it = renders_.find(pose);
  if (it == renders_.end()) return nullptr;
  if (it->second.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return nullptr;
  const Expected<PoseImages>& images = it->second.get();
  return images.ok() ? &*images : nullptr;
}

int64_t SimulatedRigGenerator::Generate(const capture::FrameRequest& request,
                                        std::span<uint8_t> buffer) {
  if (request.format.pixel_format != capture::MakeFourCc('M', 'J', 'P', 'G')) return -EINVAL;
  // While the renders of a new pose are not ready the rig is still moving:
  // the camera goes on showing the last pose it reached.
  for (size_t pose = current_.load() + 1; pose-- > 0;) {
    const PoseImages* images = Images(pose);
    if (images == nullptr) continue;
    const size_t camera = static_cast<size_t>(request.camera);
    if (camera >= images->size()) return -EINVAL;
    const std::vector<uint8_t>& jpeg = (*images)[camera];
    if (jpeg.size() > buffer.size()) return -ENOSPC;
    std::memcpy(buffer.data(), jpeg.data(), jpeg.size());
    return static_cast<int64_t>(jpeg.size());
  }
  return -EAGAIN;
}

bool SimulatedRigGenerator::MoveToNextPose() {
  const size_t next = current_.load() + 1;
  if (next >= poses_.size()) return false;
  std::lock_guard lock(mutex_);
  current_ = next;
  if (next + 1 < poses_.size() && !renders_.count(next + 1))
    renders_[next + 1] = RenderAsync(next + 1);
  // Poses two behind are never served again.
  if (next >= 2) renders_.erase(next - 2);
  return true;
}

Status SimulatedRigGenerator::WaitUntilReady() {
  std::shared_future<Expected<PoseImages>> render;
  {
    std::lock_guard lock(mutex_);
    render = renders_.at(current_.load());
  }
  const Expected<PoseImages>& images = render.get();
  if (!images.ok()) return MakeError("virtual rig: " + images.error());
  return OkStatus();
}

Expected<VirtualRig> MakeVirtualRig(const VirtualRigOptions& options) {
  if (Status st = options.Validate(); !st.ok()) return MakeError("virtual rig: " + st.error());
  auto scene = MakeSyntheticScene(options.scene);
  if (!scene.ok()) return MakeError("virtual rig: " + scene.error());
  VirtualRig rig;
  rig.scene = std::make_shared<const SyntheticScene>(std::move(*scene));
  std::vector<Pose> poses;
  for (size_t b = 0; b < rig.scene->batches.size(); ++b) {
    for (size_t e = 0; e < rig.scene->batches[b].epochs.size(); ++e) poses.push_back({b, e});
  }
  if (options.max_poses > 0 && poses.size() > static_cast<size_t>(options.max_poses)) {
    poses.resize(static_cast<size_t>(options.max_poses));
  }
  if (poses.empty()) return MakeError("virtual rig: the network has no epochs");
  rig.generator = std::make_shared<SimulatedRigGenerator>(rig.scene, std::move(poses),
                                                          options.render, options.jpeg_quality);
  rig.io = std::make_shared<capture::MockV4l2Io>(rig.generator, options.clock);
  const uint32_t fps = static_cast<uint32_t>(std::lround(options.fps));
  for (size_t i = 0; i < rig.scene->rig.cameras.size(); ++i) {
    const ImageGeometry& g = rig.scene->rig.cameras[i].geometry;
    capture::MockCameraSpec spec;
    spec.card = "rigcal virtual webcam";
    spec.bus_info = fmt::format("usb-0000:00:14.0-1.{}", i + 1);
    spec.formats = {capture::MakeFourCc('M', 'J', 'P', 'G')};
    spec.sizes = {{static_cast<uint32_t>(g.width), static_cast<uint32_t>(g.height)}};
    spec.intervals = {{1, fps}};
    // Free-running webcams: each starts at its own phase within a period.
    spec.phase_ns = static_cast<int64_t>(1e9 / options.fps * static_cast<double>(i) /
                                         static_cast<double>(rig.scene->rig.cameras.size()));
    const std::string path = fmt::format("/dev/video{}", 2 * i);
    rig.io->AddCamera(path, spec);
    capture::CameraConfig config;
    config.id = fmt::format("virtual-pci-0000:00:14.0-usb-0:1.{}:1.0", i + 1);
    config.path = path;
    config.width = static_cast<uint32_t>(g.width);
    config.height = static_cast<uint32_t>(g.height);
    config.interval = {1, fps};
    rig.cameras.push_back(config);
  }
  rig.field = rig.scene->field.surveyed;
  rig.field.Reindex();
  return rig;
}

std::unique_ptr<capture::MultiCamera> MakeVirtualGrabber(const VirtualRig& rig) {
  return std::make_unique<VirtualGrabber>(rig.io, rig.cameras);
}

}  // namespace rigcal::engine

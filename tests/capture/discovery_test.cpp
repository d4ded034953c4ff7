// SPDX-License-Identifier: Apache-2.0
// Discovery on a fake /dev and /sys: ids come from by-path links, else from
// sysfs, never from /dev/videoN order; metadata nodes are left out.
#include "capture/discovery.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <set>

#include "capture/mock/mock_v4l2.h"

namespace rigcal::capture {
namespace {
namespace fs = std::filesystem;

class DiscoveryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("rigcal_discovery_" + std::to_string(getpid()));
    fs::remove_all(root_);
    options_.dev_root = root_ / "dev";
    options_.sys_root = root_ / "sys";
    fs::create_directories(options_.dev_root / "v4l" / "by-path");
    MockCameraSpec meta;
    meta.device_caps = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
    MockCameraSpec port3;
    port3.bus_info = "usb-0000:00:14.0-3";
    MockCameraSpec port2;
    port2.bus_info = "usb-0000:00:14.0-2";
    meta.bus_info = port3.bus_info;
    AddNode("video0", port3, "1-3:1.0", "0");
    AddNode("video1", meta, "1-3:1.0", "1");
    meta.bus_info = port2.bus_info;
    AddNode("video2", port2, "1-2:1.0", "0");
    AddNode("video3", meta, "1-2:1.0", "1");
    Link(kUsbId, "video2");
    Link("pci-0000:00:14.0-usb-0:2:1.0-video-index1", "video3");
  }
  void TearDown() override { fs::remove_all(root_); }
  void AddNode(const std::string& node, MockCameraSpec spec, const std::string& usb_interface,
               const std::string& index) {
    std::ofstream(options_.dev_root / node).put('\n');
    const fs::path device =
        options_.sys_root / "devices/pci0000:00/0000:00:14.0/usb1" / usb_interface;
    fs::create_directories(device);
    const fs::path cls = options_.sys_root / "class" / "video4linux" / node;
    fs::create_directories(cls);
    fs::create_directory_symlink(fs::relative(device, cls), cls / "device");
    std::ofstream(cls / "index") << index << '\n';
    cameras_.push_back(io_.AddCamera((options_.dev_root / node).string(), spec));
  }
  void Link(const std::string& name, const std::string& node) {
    const fs::path link = options_.dev_root / "v4l" / "by-path" / name;
    fs::remove(link);
    fs::create_symlink(fs::path("../..") / node, link);
  }

  static constexpr const char* kUsbId = "pci-0000:00:14.0-usb-0:2:1.0-video-index0";
  fs::path root_;
  DiscoveryOptions options_;
  MockV4l2Io io_{std::make_shared<TestPatternGenerator>()};
  std::vector<int> cameras_;
};

TEST_F(DiscoveryTest, IdsComeFromByPathThenBusInfoAndMetadataNodesAreLeftOut) {
  const auto found = DiscoverCameras(io_, options_);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].id, kUsbId);
  EXPECT_EQ(found[0].path, (options_.dev_root / "video2").string());
  EXPECT_EQ(found[0].driver, "rigcal-mock");
  EXPECT_EQ(found[1].id, "usb-0000:00:14.0-3-video-index0");
  EXPECT_EQ(found[1].path, (options_.dev_root / "video0").string());
}

TEST_F(DiscoveryTest, AReplugUnderANewNodeKeepsItsId) {
  io_.Unplug(cameras_[2]);
  EXPECT_EQ(FindCameraPath(io_, options_, kUsbId), "");
  // udev gives it video7 this time and moves the link.
  std::ofstream(options_.dev_root / "video7").put('\n');
  fs::remove(options_.dev_root / "video2");
  fs::rename(options_.sys_root / "class/video4linux/video2",
             options_.sys_root / "class/video4linux/video7");
  Link(kUsbId, "video7");
  io_.Replug(cameras_[2], (options_.dev_root / "video7").string());
  EXPECT_EQ(FindCameraPath(io_, options_, kUsbId), (options_.dev_root / "video7").string());
}

TEST_F(DiscoveryTest, WithoutSysfsTheDevDirectoryIsScanned) {
  options_.sys_root = root_ / "no-sys";
  const auto found = DiscoverCameras(io_, options_);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].id, kUsbId);
  EXPECT_EQ(found[1].id, "usb-0000:00:14.0-3-video-index0");
}

TEST_F(DiscoveryTest, IdsThatWouldClashAreMadeUnique) {
  // Two nodes with no link and the same bus_info (a driver that names no port).
  MockCameraSpec twin;
  twin.bus_info = "platform:twin";
  AddNode("video4", twin, "twin", "0");
  AddNode("video5", twin, "twin", "0");
  const auto found = DiscoverCameras(io_, options_);
  ASSERT_EQ(found.size(), 4u);
  std::set<std::string> ids;
  for (const auto& c : found) ids.insert(c.id);
  EXPECT_EQ(ids.size(), 4u);
  EXPECT_TRUE(ids.count("platform:twin-video-index0-video4"));
  EXPECT_TRUE(ids.count(kUsbId));
}

}  // namespace
}  // namespace rigcal::capture

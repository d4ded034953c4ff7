// SPDX-License-Identifier: Apache-2.0
#pragma once
// Finding the cameras, each under an id that stays the same across reboots
// and re-plugs: the name of its /dev/v4l/by-path link (udev's path_id: the
// USB port it sits in, e.g. "pci-0000:00:14.0-usb-0:2:1.0-video-index0").
// /dev/videoN numbers follow probe order and are never used as ids. Without
// a link (no udev: an initramfs, a container) the id is the driver's bus_info
// and the node's sysfs index: "usb-0000:00:14.0-2-video-index0" (uvcvideo
// names the USB port too), "platform:vivid-003-video-index0".
// Both roots are injectable so tests can build a fake tree.

#include <filesystem>
#include <string>
#include <vector>

#include "capture/v4l2_io.h"

namespace rigcal::capture {

struct DiscoveryOptions {
  std::filesystem::path dev_root = "/dev";
  std::filesystem::path sys_root = "/sys";
};

struct DiscoveredCamera {
  std::string id;    // stable id
  std::string path;  // its node now, under dev_root
  std::string card;  // VIDIOC_QUERYCAP
  std::string driver;
  std::string bus_info;
};

// Every node that can stream video capture (metadata and output nodes are
// left out), sorted by id. Nodes that cannot be opened are logged and skipped.
std::vector<DiscoveredCamera> DiscoverCameras(V4l2Io& io, const DiscoveryOptions& options);

// The node of camera `id` now; empty when it is not there.
std::string FindCameraPath(V4l2Io& io, const DiscoveryOptions& options, const std::string& id);

}  // namespace rigcal::capture

// SPDX-License-Identifier: Apache-2.0
#include "capture/discovery.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <regex>

#include "capture/v4l2_device.h"
#include "util/log.h"

namespace rigcal::capture {
namespace fs = std::filesystem;
namespace {

bool IsVideoNodeName(const std::string& name) {
  static const std::regex pattern("video[0-9]+");
  return std::regex_match(name, pattern);
}

// videoN -> by-path link name. The links are relative ("../../video3"), so
// the node is named by the target's file name, which keeps an injected
// dev_root self-contained.
std::map<std::string, std::string> ByPathLinks(const fs::path& dev_root) {
  std::map<std::string, std::string> links;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dev_root / "v4l" / "by-path", ec)) {
    const fs::path target = fs::read_symlink(entry.path(), ec);
    if (ec) continue;
    links[target.filename().string()] = entry.path().filename().string();
  }
  return links;
}

// The node's index within its device (a UVC camera's video node is 0, its
// metadata node 1); 0 when sysfs does not say.
std::string NodeIndex(const fs::path& sys_root, const std::string& node) {
  std::string index = "0";
  if (std::ifstream in(sys_root / "class" / "video4linux" / node / "index"); in) in >> index;
  return index;
}

std::vector<std::string> VideoNodes(const DiscoveryOptions& options) {
  std::vector<std::string> nodes;
  std::error_code ec;
  for (const fs::path& dir : {options.sys_root / "class" / "video4linux", options.dev_root}) {
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (IsVideoNodeName(name)) nodes.push_back(name);
    }
    if (!nodes.empty()) break;  // sysfs knows them all; /dev is the fallback
  }
  std::sort(nodes.begin(), nodes.end());
  nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
  return nodes;
}

}  // namespace

std::vector<DiscoveredCamera> DiscoverCameras(V4l2Io& io, const DiscoveryOptions& options) {
  const auto links = ByPathLinks(options.dev_root);
  std::vector<DiscoveredCamera> cameras;
  for (const std::string& node : VideoNodes(options)) {
    const std::string path = (options.dev_root / node).string();
    V4l2Device device(io);
    const int r = device.Open(path);
    if (r == -ENOTTY) continue;  // not a capture node (metadata, output, ...)
    if (r < 0) {
      Log()->warn("{}: cannot open ({}){}", path, std::strerror(-r),
                  r == -EACCES ? "; is the user in the 'video' group?" : "");
      continue;
    }
    DiscoveredCamera camera;
    const auto link = links.find(node);
    camera.path = path;
    camera.card = device.capabilities().card;
    camera.driver = device.capabilities().driver;
    camera.bus_info = device.capabilities().bus_info;
    if (link != links.end()) {
      camera.id = link->second;
    } else if (!camera.bus_info.empty()) {
      camera.id = camera.bus_info + "-video-index" + NodeIndex(options.sys_root, node);
    } else {
      camera.id = "node-" + node;  // the driver names no bus: the best there is
    }
    cameras.push_back(std::move(camera));
  }
  // udev's path_id can repeat itself (vivid's instances share one platform
  // device, and only one of them keeps the link): such cameras fall back to
  // bus_info, and a clash that remains gets the node name, with a warning.
  std::map<std::string, int> uses;
  for (const DiscoveredCamera& c : cameras) ++uses[c.id];
  for (DiscoveredCamera& c : cameras) {
    if (uses[c.id] < 2) continue;
    const std::string by_bus = c.bus_info + "-video-index0";
    if (!c.bus_info.empty() && c.id != by_bus && uses.count(by_bus) == 0) {
      c.id = by_bus;
    } else {
      Log()->warn("{}: id '{}' is not unique; calling it '{}' (not stable across re-plugs)", c.path,
                  c.id, c.id + "-" + fs::path(c.path).filename().string());
      c.id += "-" + fs::path(c.path).filename().string();
    }
  }
  std::sort(cameras.begin(), cameras.end(),
            [](const DiscoveredCamera& a, const DiscoveredCamera& b) { return a.id < b.id; });
  return cameras;
}

std::string FindCameraPath(V4l2Io& io, const DiscoveryOptions& options, const std::string& id) {
  for (const DiscoveredCamera& c : DiscoverCameras(io, options)) {
    if (c.id == id) return c.path;
  }
  return "";
}

}  // namespace rigcal::capture

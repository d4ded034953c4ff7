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

std::string SysfsId(const fs::path& sys_root, const std::string& node) {
  const fs::path class_dir = sys_root / "class" / "video4linux" / node;
  std::error_code ec;
  const fs::path device = fs::canonical(class_dir / "device", ec);
  if (ec) return "";
  std::string index = "0";
  if (std::ifstream in(class_dir / "index"); in) in >> index;
  return "sysfs-" + device.filename().string() + "-video-index" + index;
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
    camera.id = link != links.end() ? link->second : SysfsId(options.sys_root, node);
    if (camera.id.empty()) camera.id = "node-" + node;  // no udev, no sysfs: the best there is
    camera.path = path;
    camera.card = device.capabilities().card;
    camera.driver = device.capabilities().driver;
    camera.bus_info = device.capabilities().bus_info;
    cameras.push_back(std::move(camera));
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

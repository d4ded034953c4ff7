// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/network_generator.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "calib/sim/random.h"

namespace rigcal {
namespace {
constexpr double kDegToRad = std::numbers::pi / 180.0;
}  // namespace

Status NetworkOptions::Validate() const {
  auto fail = [](const std::string& what) { return MakeError("network options: " + what); };
  if (num_batches < 1) return fail("num_batches must be >= 1");
  if (min_stations < 1 || max_stations < min_stations) {
    return fail("stations need 1 <= min_stations <= max_stations");
  }
  if (headings_per_station < 1) return fail("headings_per_station must be >= 1");
  if (!(station_radius_mm >= 0.0) || !(height_sigma_mm >= 0.0) || !(heading_jitter_deg >= 0.0) ||
      !(tilt_sigma_deg >= 0.0) || !(roll_sigma_deg >= 0.0)) {
    return fail("radii and sigmas must be >= 0");
  }
  return OkStatus();
}

Expected<std::vector<SimBatch>> MakeNetwork(const NetworkOptions& options, const SimRig& rig,
                                            uint64_t seed) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  Random random(MixSeed(seed, 3));
  std::vector<SimBatch> batches;
  for (int b = 0; b < options.num_batches; ++b) {
    SimBatch batch;
    batch.name = fmt::format("s{}", b + 1);
    const int stations =
        options.min_stations + static_cast<int>(random.Below(static_cast<uint64_t>(
                                   options.max_stations - options.min_stations + 1)));
    for (int s = 0; s < stations; ++s) {
      // Uniform in the disk: radius from the square root of a uniform.
      const double r = options.station_radius_mm * std::sqrt(random.Uniform());
      const double a = random.Uniform(0.0, 2.0 * std::numbers::pi);
      const Eigen::Vector3d station =
          options.centre_mm +
          Eigen::Vector3d(r * std::cos(a), r * std::sin(a), random.Normal(options.height_sigma_mm));
      const double step = 360.0 / options.headings_per_station;
      const double start = random.Uniform(0.0, step);
      for (int h = 0; h < options.headings_per_station; ++h) {
        SimEpoch e;
        e.id = fmt::format("e{:04d}", static_cast<int>(batch.epochs.size()));
        e.station = s;
        e.heading = h;
        const double heading =
            (start + h * step + random.Normal(options.heading_jitter_deg)) * kDegToRad;
        const Eigen::Matrix3d r_body =
            Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
            Eigen::AngleAxisd(random.Normal(options.tilt_sigma_deg) * kDegToRad,
                              Eigen::Vector3d::UnitX())
                .toRotationMatrix() *
            Eigen::AngleAxisd(random.Normal(options.roll_sigma_deg) * kDegToRad,
                              Eigen::Vector3d::UnitY())
                .toRotationMatrix();
        e.world_from_body = {r_body, station};
        e.world_from_master = e.world_from_body * rig.body_from_master;
        batch.epochs.push_back(e);
      }
    }
    batches.push_back(std::move(batch));
  }
  return batches;
}

}  // namespace rigcal

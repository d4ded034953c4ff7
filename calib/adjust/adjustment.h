// SPDX-License-Identifier: Apache-2.0
#pragma once
// Method A (single-camera multi-image resection) and method B (the rig with
// implicit constraints, paper eqs. 3-5) as Ceres problems, with per-camera
// a-posteriori variance components, robust down-weighting and rejection of
// gross errors, and the precision of every interior and relative parameter.
//
// Units: image residuals and σ in pixels; T in mm; angles φ, ω, κ in degrees
// in every reported figure (docs/camera-model.md). Relative orientations are
// master_from_cam (R_i, T_i): identity for the master.

#include <Eigen/Core>
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/adjust/initialise.h"
#include "calib/adjust/solver_options.h"
#include "calib/model/rigid3.h"
#include "calib/observations/observations.h"
#include "util/expected.h"

namespace rigcal {

using InteriorMatrix = Eigen::Matrix<double, kMaxInteriorParams, kMaxInteriorParams>;

enum class Method { kRig, kSingle };         // method B, method A
std::string_view MethodName(Method method);  // "rig", "single"

// Per interior parameter, in the camera's lens model's order: true = held fixed.
using InteriorMask = std::array<bool, kMaxInteriorParams>;

struct AdjustmentOptions {
  Method method = Method::kRig;
  int master = 0;
  // Interior parameters held at their starting values: for every camera, and
  // per camera (index = camera; may be shorter than the number of cameras).
  InteriorMask fixed_for_all{};
  std::vector<InteriorMask> fixed_per_camera;
  bool variance_components = true;  // one a-posteriori variance per camera
  bool robust = true;               // down-weighting and rejection
  double downweight_above = 2.5;    // standardised residual where Huber weights start
  double reject_above = 4.0;        // standardised residual rejected as a gross error
  int max_reweighting = 8;          // outer iterations (Ceres solves)
  // The smallest σ of an image coordinate (px) a camera is weighted with, and
  // that its residuals are standardised by: each reweighting estimates every
  // camera's σ (and the pooled one) from its residuals, and takes the larger
  // of that and min_sigma_px. Finite and positive. No detector locates a
  // marker better than a hundredth of a pixel; the estimate, which takes a
  // camera's redundancy as its share of the total (r_i = n_i T / n), falls
  // below the truth for a camera whose weight dominates the solution: it then
  // fits its own points more closely, its σ falls further, and so on. On
  // noise-free or repeated identical images (a virtual rig's soak: 8 cameras,
  // 448 epochs of 24 poses) that ran six cameras' σ down to 1e-6 px against
  // 0.06 px for the other two, weights 1e9 apart: 8284 of 181 855 image
  // points rejected, the solves stopped at their iteration limit. A camera
  // whose estimate falls below min_sigma_px is named in the result's
  // warnings; its sigma_px is min_sigma_px.
  double min_sigma_px = 0.01;
  // The fewest image points an exterior orientation keeps in the adjustment:
  // method B's epoch pose counts those of every camera of the epoch, method
  // A's pose those of its one image; rejected ones do not count. A pose left
  // with fewer (by the data, or by the rejections of a reweighting) is taken
  // out of the adjustment with all its image points, before the next solve,
  // and named in the result's warnings (epoch, camera in method A); its
  // world_from_master / world_from_cam is then empty and its image points
  // are neither observations nor residuals, as for an image the
  // initialisation left out. Fewer than 3 points (6 equations for the pose's
  // 6 unknowns) leave the pose undetermined and the normal matrix singular:
  // no standard deviations, and solves that wander along the free
  // directions. Exactly 3 fix it without redundancy: it fits them exactly
  // and they add nothing to the other unknowns at given weights (only
  // their zero residuals to the σ estimates), but leave the covariance's
  // Schur complement to round-off; the default of 4 takes such a pose out
  // too. At least 3.
  int min_pose_points = 4;
  int max_solver_iterations = 100;  // per solve
  // The robust loss of the first solve (solver_options.h), on each image
  // point's weighted residual (px): it starts from the closed forms and may
  // meet gross errors before any are rejected. Later solves are plain least
  // squares with the estimated weights.
  LossKind loss = LossKind::kHuber;
  double loss_scale = 2.0;  // px
  // Ceres's convergence tolerances of every solve.
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  int num_threads = 2;
  bool compute_covariance = true;

  bool IsFixed(int camera, int param) const;
  Status Validate(int num_cameras) const;
};

// The spread of method A's per-epoch relative orientations (standard
// deviations over epochs).
struct RelativeSpread {
  int epochs = 0;
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d phi_omega_kappa_deg = Eigen::Vector3d::Zero();
};

struct CameraAdjustment {
  int index = 0;
  CameraInterior interior;
  // σ of each interior parameter (0 when held fixed, NaN when unavailable),
  // in the lens model's order; the first interior.size() are used.
  std::array<double, kMaxInteriorParams> interior_sigma{};
  InteriorMatrix interior_correlation = InteriorMatrix::Identity();
  std::optional<Rigid3d> master_from_cam;  // none when never seen with the master
  // σ of T_x, T_y, T_z (mm) and φ, ω, κ (deg) of the relative orientation
  // (method B; NaN for method A, which reports a spread instead).
  Eigen::Matrix<double, 6, 1> relative_sigma = Eigen::Matrix<double, 6, 1>::Zero();
  std::optional<RelativeSpread> spread;                    // method A
  double rms_x_px = 0.0, rms_y_px = 0.0, rms_xy_px = 0.0;  // back-projection
  int observations = 0;                                    // image points used
  int images = 0;                                          // images used
  int downweighted = 0;                                    // image points with weight < 1
  int rejected = 0;                                        // image points rejected as gross errors
  // A-posteriori σ of an image coordinate (variance component), as the
  // camera is weighted: not below AdjustmentOptions::min_sigma_px.
  double sigma_px = 1.0;
  // σ0²·Q of the camera's interior and relative parameters: the interior
  // (kMaxInteriorParams rows, the lens model's order, the first
  // interior.size() used, zero rows for parameters held fixed), then the
  // relative orientation master_from_cam (angle-axis 3 in rad, T 3 in mm;
  // method B's slaves only, zero otherwise), with their cross terms. NaN
  // without the covariance.
  static constexpr int kCovarianceSize = kMaxInteriorParams + 6;
  Eigen::Matrix<double, kCovarianceSize, kCovarianceSize> covariance =
      Eigen::Matrix<double, kCovarianceSize, kCovarianceSize>::Constant(
          std::numeric_limits<double>::quiet_NaN());
};

// One image point of the adjustment after the last solve: the residual is
// projected minus measured in pixel (col, row); the robust weight is 1 in
// full, below 1 down-weighted, 0 rejected (the variance component of its
// camera comes on top).
struct ObservationResidual {
  int epoch = 0;
  int camera = 0;
  uint16_t code = 0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();  // NaN where it no longer projects
  double weight = 1.0;
};

struct RejectedPoint {
  int epoch = 0;
  int camera = 0;
  uint16_t code = 0;
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();
};

// A control point given an a-priori σ (field.csv `sigma_mm`): a weighted
// observation whose object coordinates are adjusted with the rest.
// An unsurveyed field as the self-calibration found it (docs/formats.md,
// "Unsurveyed fields"), in the object frame of its first plane.
struct FieldEstimate {
  struct Point {
    uint16_t code = 0;
    Eigen::Vector3d xyz_mm = Eigen::Vector3d::Zero();
    // A-posteriori σ of X, Y, Z (mm) of the field's shape: the covariance
    // S-transformed to the inner constraints of all points (free_network.h),
    // without the object frame's own uncertainty; NaN without the covariance.
    Eigen::Vector3d sigma_mm = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    int rays = 0;  // image points in use
    // Its nominal position on its plane mapped by the plane's estimated pose
    // minus the estimate (mm): how far the marker sits from where it was
    // meant to be; zero for a free marker.
    Eigen::Vector3d off_nominal_mm = Eigen::Vector3d::Zero();
  };
  struct Plane {
    std::string name;
    Rigid3d world_from_plane;
    double flatness_rms_mm = 0.0;  // RMS of its points' distances from the plane
    int points = 0;
  };
  struct Distance {
    uint16_t a = 0, b = 0;
    double given_mm = 0.0, sigma_mm = 0.0, estimated_mm = 0.0;
    double residual_mm() const { return estimated_mm - given_mm; }
  };
  std::vector<Point> points;  // by code
  std::vector<Plane> planes;
  std::vector<Distance> distances;
  // σ of the field's scale (ppm): from the distances, and the nominal
  // positions where there is none; NaN without the covariance.
  double scale_sigma_ppm = std::numeric_limits<double>::quiet_NaN();
  // Variance components of the nominal positions (AdjustmentOptions::
  // variance_components): the a-posteriori σ over the stated sigma_mm (in
  // the plane) and sigma_n_mm (across), by which they were weighted in the
  // end; 1 when not estimated. Their redundancy (equations' worth): below 10,
  // the factor is not estimated.
  double nominal_sigma_factor_in = 1.0, nominal_sigma_factor_across = 1.0;
  double nominal_redundancy_in = 0.0, nominal_redundancy_across = 0.0;
  double max_sigma_mm() const;  // the largest σ of a point's axis; NaN without the covariance
};

struct AdjustedControlPoint {
  uint16_t code = 0;
  Eigen::Vector3d surveyed_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d adjusted_mm = Eigen::Vector3d::Zero();
  double sigma_apriori_mm = 0.0;
  // A-posteriori σ of X, Y, Z (mm) from the covariance; NaN without it.
  Eigen::Vector3d sigma_mm = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

struct AdjustmentResult {
  Method method = Method::kRig;
  int master = 0;
  std::vector<CameraAdjustment> cameras;
  std::vector<std::vector<std::optional<Rigid3d>>> world_from_cam;  // [epoch][camera]
  std::vector<std::optional<Rigid3d>> world_from_master;            // [epoch], method B
  int observations = 0;                                             // n: observation equations
  int unknowns = 0;                                                 // h
  int dof = 0;                                                      // T = n - h
  double sigma0_px = 0.0;
  int iterations = 0;    // Ceres iterations over all solves
  int reweightings = 0;  // outer iterations
  // The solver's outcome: Ceres's termination type of the final solve, whose
  // solution this is ("CONVERGENCE", or "NO_CONVERGENCE" when it stopped at
  // max_solver_iterations), and Ceres's message where it is not CONVERGENCE.
  // Every solve that stopped short of convergence is counted, and said in
  // `warnings`.
  std::string termination = "CONVERGENCE";
  std::string termination_message;
  int solves = 0;                // Ceres solves
  int solves_not_converged = 0;  // of them, ended other than CONVERGENCE
  bool covariance_ok = false;
  std::vector<RejectedPoint> rejected;
  std::vector<ObservationResidual> residuals;          // every image point, rejected ones included
  std::vector<AdjustedControlPoint> adjusted_control;  // weighted ones, by code
  std::optional<FieldEstimate> field;                  // an unsurveyed field's, as found
  std::vector<std::string> warnings;

  // Largest |correlation| between two interior parameters of a camera.
  struct Correlation {
    int camera = 0;
    LensModelId model = LensModelId::kFraser;  // the camera's: a and b index its parameters
    int a = 0, b = 0;
    double value = 0.0;
  };
  Correlation LargestInteriorCorrelation() const;
  // RMS of adjusted - surveyed over the weighted control points (mm).
  Eigen::Vector3d ControlCorrectionRms() const;
  // result.json's `termination`: the type, then ": " and the message where
  // it is not CONVERGENCE.
  std::string TerminationText() const;
  bool converged() const { return termination == "CONVERGENCE"; }
  std::string Summary() const;
};

// Runs the adjustment from `start` (initialise.h). Fails, naming the camera,
// on data it cannot adjust (a camera with no image, a slave never seen with
// the rest of the rig in method B, a solve that fails or leaves no usable
// solution). A solve that stops at its iteration limit is not a failure: the
// result says so (termination, warnings).
Expected<AdjustmentResult> Adjust(const CalibrationData& data, const InitialState& start,
                                  const AdjustmentOptions& options);

// Method A's relative orientation of camera `cam` to the master: mean over
// the epochs where both were resected, with the spread.
std::optional<std::pair<Rigid3d, RelativeSpread>> MeanRelativeOrientation(
    const std::vector<std::vector<std::optional<Rigid3d>>>& world_from_cam, int cam, int master);

}  // namespace rigcal

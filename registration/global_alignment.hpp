#pragma once
/// Registration without an initial guess, by point pair feature voting (Drost, Ulrich, Navab and
/// Ilic, "Model globally, match locally", CVPR 2010): suited to CAD parts made of planes, where
/// local descriptors such as FPFH are all alike. The model's oriented point pairs are hashed once;
/// for sampled scan reference points, every pair they form votes for (model point, rotation about
/// the normal); the peaks give pose hypotheses, which are clustered. The strongest clusters are
/// screened by a quick ICP on a ~3000-point subset of the scan, and the fittest is refined by ICP
/// on every point (alignScanToModel). Hypotheses are ranked by fitness x coverage
/// (view_coverage.hpp): the share of the scan near the model that lies on it times the share of
/// the model's expected visible surface that the scan covers, so that clutter beside the part
/// does not sink the right pose and a pose hanging the model over empty or other surfaces does
/// not win. The result is rejected as ambiguous when a different pose scores almost as well (a
/// view that shows too little of it); poses that differ by the model's own symmetry are the same
/// pose.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>

#include "registration/icp.hpp"
#include "registration/model_symmetry.hpp"
#include "registration/registration_model.hpp"
#include "registration/view_coverage.hpp"

namespace lscan::registration {

struct GlobalAlignmentOptions {
  /// Sampling distance of both clouds for the voting (mm); 0 = 5 % of the model's bounding-box
  /// diagonal. Also the distance quantum of the features.
  double voxel_mm = 0.0;
  /// Angle bins over 2 pi for the feature angles and the voted rotation.
  int angle_bins = 30;
  /// Every n-th downsampled scan point is a reference point.
  int reference_stride = 5;
  /// Scan normal estimation radius (mm); 0 = 2 x voxel_mm.
  double normal_radius_mm = 0.0;
  /// Strongest pose clusters screened by ICP.
  int hypotheses_refined = 8;
  /// A second pose (more than 2 mm or 2 deg away) makes the result ambiguous (not registered)
  /// when its score (fitness x coverage) is within this margin of the best, or when it would
  /// itself be accepted (coverage >= min_coverage) and, on the scan points near either pose
  /// (sharedFitness), the best leads it by less than this margin: lead = the best's explained
  /// share - the rival's - the share the best leaves unexplained (when the best does not explain
  /// the scan either, as for another object, a rival nearly as good is an alternative).
  double min_fitness_margin = 0.02;
  /// A pose found from no guess must put this share of the scan points in the model's bounding
  /// region on the model (stricter than icp.min_fitness): a 70 x 45 x 30 mm box scanned like the
  /// prism target lands at fitness 0.81-0.82 (RMSE 0.30-0.34 mm), the prism itself at >= 0.99.
  double min_fitness = 0.9;
  /// ... and cover this share of the model's expected visible surface (view_coverage.hpp).
  /// A right pose covers nearly all of it (>= 0.999 over the twin's scene set); wrong poses on
  /// clutter cover 0.3-0.7 of it.
  double min_coverage = 0.9;
  /// ... and have had this share of its visible side in view (ViewCoverage::seen_share): less
  /// is "too little of the part seen" (a sweep or a laser line that only grazes it), whose pose
  /// rests on a few small faces.
  double min_seen_share = 0.3;
  /// Cell of the coverage's columns and voxels (mm); 0 = icp.inlier_distance_mm.
  double coverage_cell_mm = 0.0;
  IcpOptions icp;
  /// The model's symmetry (model_symmetry.hpp; none by default): poses equivalent under it are
  /// one pose, not an ambiguity, and an axial part's rotation about its axis is left free.
  ModelSymmetry symmetry;
};

struct GlobalAlignmentResult {
  /// The best refined hypothesis; `icp.registered` false (with the reason) if none passed or the
  /// answer is ambiguous.
  IcpResult icp;
  int hypotheses_scored = 0;   ///< pose clusters from the voting
  int hypotheses_refined = 0;  ///< screening ICP runs
  /// Best screening score (fitness x coverage) among poses distinct from the result (0 if none).
  double runner_up_fitness = 0.0;
  double best_score = 0.0;  ///< the screening score of the result's hypothesis
  ViewCoverage coverage;    ///< of the final pose
  std::int64_t search_ns = 0;  ///< normals, voting, clustering and screening (steady clock)
  std::int64_t refine_ns = 0;  ///< the final ICP on every scan point
};

/// Two poses compared on the same scan points: those near either pose (inside its fitness
/// region, or beyond it on the plane of their closest model point: IcpResult::region_count).
/// Each pose's own fitness counts only the points near it, so a pose that leaves part of the
/// part's points beyond its region (a box turned upside down: its step and boss outside the
/// flipped box) looks as fit as the right one; here those points count against it. The
/// ambiguity test of GlobalAligner::align compares distinct poses so.
struct SharedFitness {
  double a = 0.0;  ///< share of the shared points pose a explains (closest model point within
                   ///< icp.inlier_distance_mm)
  double b = 0.0;  ///< the same for pose b
  int shared = 0;  ///< points near either pose
};
SharedFitness sharedFitness(const RegistrationModel& model, const IcpOptions& options,
                            const Eigen::Isometry3d& T_model_scan_a,
                            const Eigen::Isometry3d& T_model_scan_b,
                            std::span<const Eigen::Vector3d> points_scan_mm);

/// Holds the model's hashed point pairs; build once per model and reuse for every scan. `model`
/// must outlive the aligner. align() is const and may run concurrently.
class GlobalAligner {
 public:
  explicit GlobalAligner(const RegistrationModel& model,
                         const GlobalAlignmentOptions& options = {});
  ~GlobalAligner();
  GlobalAligner(const GlobalAligner&) = delete;
  GlobalAligner& operator=(const GlobalAligner&) = delete;

  /// Pose of the model relative to the scan from no initial guess (see IcpResult::T_model_scan).
  /// `viewpoint_scan_mm`: a sensor position in the scan frame, to orient the scan normals towards
  /// it (visible surfaces face the sensor); default 1 m above the scan centroid along +z.
  /// `footprint`: where the sensor saw anything (from the whole cloud, support included); default:
  /// built from `points_scan_mm`.
  GlobalAlignmentResult align(std::span<const Eigen::Vector3d> points_scan_mm,
                              const std::optional<Eigen::Vector3d>& viewpoint_scan_mm = {},
                              const ViewFootprint* footprint = nullptr) const;

  /// Cell of the coverage test (mm).
  double coverageCellMm() const;

  const GlobalAlignmentOptions& options() const { return options_; }

 private:
  struct PairTable;
  const RegistrationModel& model_;
  GlobalAlignmentOptions options_;
  std::unique_ptr<PairTable> table_;
};

}  // namespace lscan::registration

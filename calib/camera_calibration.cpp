#include "calib/camera_calibration.hpp"

#include "calib/charuco_board.hpp"
#include "calib/hand_eye.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace lscan::calib {
namespace {

/// Index map of a renumbering: new feature k = (c, r) takes raw feature perm[k].
using Permutation = std::vector<int>;

/// The renumbering by a symmetry of the grid: new feature (c, r) takes the raw feature at
/// centre + M ((c, r) - centre), M = [m00 m01; m10 m11] a signed permutation matrix. The
/// off-diagonal ones (quarter turns, diagonal mirrors) exist only for square grids (nullopt else).
std::optional<Permutation> gridPermutation(int cols, int rows, int m00, int m01, int m10,
                                           int m11) {
  if ((m01 != 0 || m10 != 0) && cols != rows) return std::nullopt;
  Permutation p(static_cast<std::size_t>(cols * rows));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      // Doubled coordinates about the centre keep half-integer centres exact.
      const int dc = 2 * c - (cols - 1), dr = 2 * r - (rows - 1);
      const int oc = (m00 * dc + m01 * dr + (cols - 1)) / 2;
      const int orow = (m10 * dc + m11 * dr + (rows - 1)) / 2;
      p[static_cast<std::size_t>(r * cols + c)] = orow * cols + oc;
    }
  }
  return p;
}

/// The 8 signed permutation matrices (rows m00 m01 m10 m11): identity, mirrors, turns.
constexpr std::array<std::array<int, 4>, 8> kGridSymmetries{{{1, 0, 0, 1},
                                                             {-1, 0, 0, 1},
                                                             {1, 0, 0, -1},
                                                             {-1, 0, 0, -1},
                                                             {0, -1, 1, 0},
                                                             {0, 1, -1, 0},
                                                             {0, 1, 1, 0},
                                                             {0, -1, -1, 0}}};

/// Renumbering by q quarter turns (q = 0..3) of the grid; q = 1, 3 only for square grids.
std::optional<Permutation> quarterTurnPermutation(int cols, int rows, int q) {
  switch (q & 3) {
    case 0:
      return gridPermutation(cols, rows, 1, 0, 0, 1);
    case 1:
      return gridPermutation(cols, rows, 0, -1, 1, 0);
    case 2:
      return gridPermutation(cols, rows, -1, 0, 0, -1);
    default:
      return gridPermutation(cols, rows, 0, 1, -1, 0);
  }
}

std::vector<Eigen::Vector2d> applyPermutation(const std::vector<Eigen::Vector2d>& raw,
                                              const Permutation& p) {
  std::vector<Eigen::Vector2d> out(raw.size());
  for (std::size_t k = 0; k < raw.size(); ++k) out[k] = raw[static_cast<std::size_t>(p[k])];
  return out;
}

/// Least-squares affine map xy -> uv: uv ~ L xy + o. Returns L.
Eigen::Matrix2d affineLinearPart(const std::vector<Eigen::Vector3d>& xy,
                                 const std::vector<Eigen::Vector2d>& uv) {
  Eigen::MatrixXd A(static_cast<Eigen::Index>(xy.size()), 3);
  Eigen::MatrixXd B(static_cast<Eigen::Index>(xy.size()), 2);
  for (std::size_t k = 0; k < xy.size(); ++k) {
    A.row(static_cast<Eigen::Index>(k)) << xy[k].x(), xy[k].y(), 1.0;
    B.row(static_cast<Eigen::Index>(k)) = uv[k].transpose();
  }
  const Eigen::MatrixXd X = A.colPivHouseholderQr().solve(B);  // 3 x 2
  return X.topRows<2>().transpose();
}

/// Whether renumbering p maps the board layout onto itself by an isometry (rotation or mirror).
bool isLayoutSymmetry(const std::vector<Eigen::Vector3d>& layout, const Permutation& p) {
  std::vector<Eigen::Vector2d> moved(layout.size());
  for (std::size_t k = 0; k < layout.size(); ++k)
    moved[k] = layout[static_cast<std::size_t>(p[k])].head<2>();
  const Eigen::Matrix2d L = affineLinearPart(layout, moved);
  if (!((L.transpose() * L - Eigen::Matrix2d::Identity()).norm() < 1e-9)) return false;
  Eigen::MatrixXd A(static_cast<Eigen::Index>(layout.size()), 3);
  Eigen::MatrixXd B(static_cast<Eigen::Index>(layout.size()), 2);
  for (std::size_t k = 0; k < layout.size(); ++k) {
    A.row(static_cast<Eigen::Index>(k)) << layout[k].x(), layout[k].y(), 1.0;
    B.row(static_cast<Eigen::Index>(k)) = moved[k].transpose();
  }
  const Eigen::MatrixXd X = A.colPivHouseholderQr().solve(B);
  return (A * X - B).norm() < 1e-9 * (1.0 + B.norm());
}

double meanIntensity(const cv::Mat& img, const Eigen::Vector2d& uv, int half) {
  const int u0 = static_cast<int>(std::lround(uv.x()));
  const int v0 = static_cast<int>(std::lround(uv.y()));
  double sum = 0.0;
  int n = 0;
  for (int v = std::max(0, v0 - half); v <= std::min(img.rows - 1, v0 + half); ++v)
    for (int u = std::max(0, u0 - half); u <= std::min(img.cols - 1, u0 + half); ++u) {
      sum += img.at<std::uint8_t>(v, u);
      ++n;
    }
  return n > 0 ? sum / n : 0.0;
}

/// Sum over inner squares of (-1)^(c + r) * intensity at the square's centre: negative when the
/// square spanned by features 0, 1, cols, cols + 1 (parity 0) and its parity class are dark.
double chessParityContrast(const cv::Mat& img, const std::vector<Eigen::Vector2d>& f, int cols,
                           int rows) {
  double s = 0.0;
  for (int r = 0; r + 1 < rows; ++r) {
    for (int c = 0; c + 1 < cols; ++c) {
      const auto at = [&](int cc, int rr) { return f[static_cast<std::size_t>(rr * cols + cc)]; };
      const Eigen::Vector2d centre =
          0.25 * (at(c, r) + at(c + 1, r) + at(c, r + 1) + at(c + 1, r + 1));
      const double sign = (c + r) % 2 == 0 ? 1.0 : -1.0;
      s += sign * meanIntensity(img, centre, 2);
    }
  }
  return s;
}

/// The canonical numbering rule of the header, applied to OpenCV's raw feature order.
void canonicalize(const cv::Mat& img, const BoardSpec& board, std::vector<Eigen::Vector2d> raw,
                  BoardDetection& out) {
  const std::vector<Eigen::Vector3d> layout = boardPointsTargetMm(board);
  struct Candidate {
    std::vector<Eigen::Vector2d> features;
    Eigen::Matrix2d L;
  };
  std::vector<Candidate> candidates;
  for (const std::array<int, 4>& m : kGridSymmetries) {
    const std::optional<Permutation> p =
        gridPermutation(board.cols, board.rows, m[0], m[1], m[2], m[3]);
    if (!p || !isLayoutSymmetry(layout, *p)) continue;
    Candidate cand;
    cand.features = applyPermutation(raw, *p);
    cand.L = affineLinearPart(layout, cand.features);
    // Rule 1: z into the board <=> +x then +y turn like u then v (positive determinant).
    if (cand.L.determinant() > 0.0) candidates.push_back(std::move(cand));
  }
  if (candidates.empty()) {
    out.found = false;
    out.problem = ViewProblem::kAmbiguous;
    out.reason =
        "ambiguous: no numbering of the detected features is right-handed with z into the board "
        "(a mirrored image?)";
    return;
  }
  // Rule 2: colour of the first square (chessboards). It removes the half turn when cols + rows
  // is odd, and the quarter turns of a square board with an odd number of corners a side.
  if (candidates.size() > 1 && board.type == BoardType::kChessboard) {
    std::vector<Candidate> coloured;
    for (Candidate& cand : candidates) {
      const double s = chessParityContrast(img, cand.features, board.cols, board.rows);
      if ((s < 0.0) != board.inverted) coloured.push_back(cand);
    }
    if (!coloured.empty()) candidates = std::move(coloured);
  }
  std::size_t chosen = 0;
  if (candidates.size() > 1) {
    // Rule 3: +x points right in the image (+u), ties towards +v.
    for (std::size_t k = 1; k < candidates.size(); ++k) {
      const Eigen::Vector2d xk = candidates[k].L.col(0).normalized();
      const Eigen::Vector2d xc = candidates[chosen].L.col(0).normalized();
      if (xk.x() > xc.x() + 1e-12 || (std::abs(xk.x() - xc.x()) <= 1e-12 && xk.y() > xc.y()))
        chosen = k;
    }
    out.ambiguous_180 = true;
    out.ambiguous_90 = candidates.size() >= 4;
  }
  out.features_px = std::move(candidates[chosen].features);
  out.found = true;
}

const char* boardTypeText(BoardType type) {
  switch (type) {
    case BoardType::kChessboard:
      return "chessboard";
    case BoardType::kCircles:
      return "circle grid";
    case BoardType::kAsymmetricCircles:
      return "asymmetric circle grid";
    case BoardType::kCharuco:
      return "ChArUco board";
  }
  return "board";
}

cv::Mat wrap(const ImageView& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.data),
                 static_cast<std::size_t>(image.stride_bytes));
}

/// T_old_new of a renumbering: p_old = T_old_new p_new for every feature (a rigid motion in the
/// board plane, fitted exactly to the layout: 2-D Procrustes).
Eigen::Isometry3d renumberingTransform(const std::vector<Eigen::Vector3d>& layout,
                                       const Permutation& p) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3d& q : layout) c += q.head<2>();
  c /= static_cast<double>(layout.size());  // a symmetry maps the centroid onto itself
  double dot = 0.0, cross = 0.0;
  for (std::size_t k = 0; k < layout.size(); ++k) {
    const Eigen::Vector2d a = layout[k].head<2>() - c;
    const Eigen::Vector2d b = layout[static_cast<std::size_t>(p[k])].head<2>() - c;
    dot += a.dot(b);
    cross += a.x() * b.y() - a.y() * b.x();
  }
  const double theta = std::atan2(cross, dot);
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(theta).toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation().head<2>() = c - R * c;
  return T;
}

double rotationAngleOf(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(Eigen::Quaterniond(R).normalized()).angle();
}

constexpr double kRadToDeg = 57.295779513082320877;

/// The consistency step of the canonical numbering rule within each target placement (see the
/// header): turn_step[k] = 1 (quarter turns open), 2 (half turn open) or 4 (decided).
bool makeNumberingConsistent(const BoardSpec& board, const std::vector<int>& turn_step,
                             std::vector<CalibratedView>& views,
                             const std::vector<std::optional<Eigen::Isometry3d>>& poses,
                             std::string& reason) {
  const std::vector<Eigen::Vector3d> layout = boardPointsTargetMm(board);
  std::array<Permutation, 4> perm;
  std::array<Eigen::Isometry3d, 4> T_old_new;
  std::array<bool, 4> exists{};
  for (int q = 0; q < 4; ++q) {
    if (auto p = quarterTurnPermutation(board.cols, board.rows, q); p && isLayoutSymmetry(layout, *p)) {
      perm[q] = *p;
      T_old_new[q] = renumberingTransform(layout, *p);
      exists[q] = true;
    }
  }
  std::vector<int> turns(views.size(), 0);
  const auto turned = [&](std::size_t k, int q) { return views[k].T_cam_target * T_old_new[q]; };
  const auto candidates = [&](std::size_t k) {
    std::vector<int> qs;
    for (int q = 0; q < 4; q += turn_step[k]) {
      if (exists[q]) qs.push_back(q);
    }
    return qs;
  };
  std::map<int, std::vector<std::size_t>> groups;
  for (std::size_t k = 0; k < views.size(); ++k) groups[views[k].target].push_back(k);
  for (const auto& group : groups) {
    // Plain references, not a structured binding: the lambdas below capture them, and clang 14
    // cannot capture a structured binding.
    const auto& target = group.first;
    const auto& members = group.second;
    std::size_t ref = members.front();
    for (std::size_t k : members) {
      if (turn_step[k] == 4) {
        ref = k;
        break;
      }
    }
    bool any_open = false;
    std::size_t prev = ref;
    // First choice: with robot poses, the camera motion relative to the reference view rotates
    // by the same angle as the flange does; without, the rotation closest to the previous view's.
    for (std::size_t k : members) {
      if (k == ref || turn_step[k] == 4) continue;
      any_open = true;
      double best_cost = 1e300;
      for (int q : candidates(k)) {
        const Eigen::Matrix3d R = turned(k, q).rotation();
        double cost = 0.0;
        if (poses[ref] && poses[k]) {
          const double angle_A = rotationAngleOf((poses[k]->inverse() * *poses[ref]).rotation());
          cost = std::abs(rotationAngleOf(R * views[ref].T_cam_target.rotation().transpose()) -
                          angle_A);
        } else {
          cost = rotationAngleOf(R * turned(prev, turns[prev]).rotation().transpose());
        }
        if (cost < best_cost - 1e-12) {
          best_cost = cost;
          turns[k] = q;
        }
      }
      prev = k;
    }
    if (turn_step[ref] != 4) any_open = true;
    // Then, with three or more robot poses: the numbering that makes the board's pose in the base
    // frame agree with the reference view's, given the closed-form hand-eye; iterated.
    std::vector<std::size_t> posed;
    for (std::size_t k : members) {
      if (poses[k]) posed.push_back(k);
    }
    if (!any_open || posed.size() < 3 || !poses[ref]) continue;
    // The hand-eye from the views in `use`; every posed view then takes its best turn under it.
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    const auto solve = [&](const std::vector<std::size_t>& use) {
      bool have = false;
      for (int iteration = 0; iteration < 10; ++iteration) {
        std::vector<HandEyeView> he_views;
        for (std::size_t k : use) he_views.push_back({*poses[k], turned(k, turns[k]), target});
        const HandEyeResult he = calibrateHandEye(he_views);
        if (!he.valid) break;
        X = he.T_end_cam;
        have = true;
        const Eigen::Matrix3d R_ref = (*poses[ref] * X * turned(ref, turns[ref])).rotation();
        bool changed = false;
        for (std::size_t k : posed) {
          if (k == ref || turn_step[k] == 4) continue;
          int best = turns[k];
          double best_angle = 1e300;
          for (int q : candidates(k)) {
            const double angle = rotationAngleOf(
                (*poses[k] * X * turned(k, q)).rotation() * R_ref.transpose());
            if (angle < best_angle - 1e-12) {
              best_angle = angle;
              best = q;
            }
          }
          if (best != turns[k]) {
            turns[k] = best;
            changed = true;
          }
        }
        if (!changed) break;
      }
      return have;
    };
    if (!solve(posed)) continue;
    // No consistent numbering: a view's board pose in the base frame is farther from the
    // reference's than half the angle between two candidate numberings, whichever it takes.
    int min_step = 4;
    for (std::size_t k : members) min_step = std::min(min_step, turn_step[k]);
    const double limit = (min_step == 1 ? 0.25 : 0.5) * M_PI;
    // Each view is checked against the hand-eye of the others (a wrong view biases a hand-eye it
    // takes part in toward itself), over all its candidate numberings; the worst offender is set
    // aside and the rest checked again, until all remaining views agree.
    std::vector<double> angles(posed.size(), 0.0);
    std::vector<bool> excluded(posed.size(), false);
    const auto angleAgainstOthers = [&](std::size_t i) {
      const std::size_t k = posed[i];
      std::vector<HandEyeView> he_views;
      for (std::size_t j = 0; j < posed.size(); ++j) {
        if (j != i && !excluded[j]) {
          he_views.push_back({*poses[posed[j]], turned(posed[j], turns[posed[j]]), target});
        }
      }
      if (he_views.size() < 3) return -1.0;
      const HandEyeResult he = calibrateHandEye(he_views);
      if (!he.valid) return -1.0;
      const Eigen::Isometry3d& X_k = he.T_end_cam;
      const Eigen::Matrix3d R_ref = (*poses[ref] * X_k * turned(ref, turns[ref])).rotation();
      double best = 1e300;
      for (int q : candidates(k)) {
        best = std::min(best, rotationAngleOf((*poses[k] * X_k * turned(k, q)).rotation() *
                                              R_ref.transpose()));
      }
      return best;
    };
    for (;;) {
      std::size_t worst = posed.size();
      for (std::size_t i = 0; i < posed.size(); ++i) {
        if (posed[i] == ref || excluded[i]) continue;
        angles[i] = angleAgainstOthers(i);
        if (angles[i] > limit && (worst == posed.size() || angles[i] > angles[worst])) worst = i;
      }
      if (worst == posed.size()) break;
      excluded[worst] = true;
    }
    std::vector<std::size_t> bad;
    for (std::size_t i = 0; i < posed.size(); ++i) {
      if (!excluded[i]) continue;
      excluded[i] = false;  // its angle against the views that agree
      const double angle = angleAgainstOthers(i);
      excluded[i] = true;
      if (angle >= 0.0) angles[i] = angle;
      bad.push_back(posed[i]);
    }
    std::string disagree;
    for (std::size_t k : bad) {
      const std::size_t i = static_cast<std::size_t>(
          std::find(posed.begin(), posed.end(), k) - posed.begin());
      char buf[96];
      std::snprintf(buf, sizeof buf, "%sview %d (%.1f deg)", disagree.empty() ? "" : ", ",
                    views[k].view, angles[i] * kRadToDeg);
      disagree += buf;
    }
    if (!disagree.empty()) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.0f", limit * kRadToDeg);
      reason = "ambiguous: no consistent numbering of the board in target placement " +
               std::to_string(target) + ": with the closed-form hand-eye of the other views, "
               "the board's pose in the base frame in " + disagree + " differs from view " +
               std::to_string(views[ref].view) + "'s by more than " + buf +
               " deg whatever the numbering (the board moved, or a robot pose is wrong)";
      return false;
    }
  }
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (turns[k] == 0) continue;
    views[k].T_cam_target = turned(k, turns[k]);
    views[k].features_px = applyPermutation(views[k].features_px, perm[turns[k]]);
    views[k].quarter_turns = turns[k];
    views[k].half_turned = turns[k] == 2;
  }
  return true;
}

}  // namespace

const char* viewProblemName(ViewProblem problem) {
  switch (problem) {
    case ViewProblem::kNone:
      return "";
    case ViewProblem::kNotFound:
      return "not found";
    case ViewProblem::kWrongCount:
      return "wrong count";
    case ViewProblem::kAmbiguous:
      return "ambiguous";
    case ViewProblem::kDegenerate:
      return "degenerate";
    case ViewProblem::kImageSize:
      return "image size";
  }
  return "";
}

std::string listSkippedViews(std::span<const SkippedView> skipped,
                             const std::function<std::string(int view)>& label) {
  std::string out;
  for (const SkippedView& s : skipped) {
    if (!out.empty()) out += "\n";
    out += "  view " + std::to_string(s.view);
    if (label) {
      const std::string l = label(s.view);
      if (!l.empty()) out += " (" + l + ")";
    }
    out += ": " + s.reason;
  }
  return out;
}

std::string tooFewViewsReason(const CameraCalibrationResult& result, int total_views,
                              const std::function<std::string(int view)>& label) {
  std::string out = "only " + std::to_string(result.usable_views) + " of " +
                    std::to_string(total_views) + " views usable (need " +
                    std::to_string(result.views_needed) + ")";
  if (!result.skipped.empty()) out += ":\n" + listSkippedViews(result.skipped, label);
  return out;
}

std::optional<std::string> degenerateFeatures(const std::vector<Eigen::Vector2d>& features_px,
                                              const BoardSpec& board) {
  for (std::size_t k = 0; k < features_px.size(); ++k) {
    if (!features_px[k].allFinite()) {
      return "feature " + std::to_string(k) + " has a non-finite coordinate";
    }
  }
  if ((board.type != BoardType::kCharuco &&
       features_px.size() != static_cast<std::size_t>(board.cols * board.rows)) ||
      features_px.size() < 3) {
    return std::nullopt;
  }
  for (std::size_t a = 0; a < features_px.size(); ++a) {
    for (std::size_t b = a + 1; b < features_px.size(); ++b) {
      if ((features_px[a] - features_px[b]).norm() < 0.5) {
        return "features " + std::to_string(a) + " and " + std::to_string(b) +
               " are less than half a pixel apart";
      }
    }
  }
  // The spread of the features across their thinnest image direction (RMS about the mean).
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : features_px) mean += p;
  mean /= static_cast<double>(features_px.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& p : features_px) cov += (p - mean) * (p - mean).transpose();
  cov /= static_cast<double>(features_px.size());
  const double thinnest = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(
                                                      cov, Eigen::EigenvaluesOnly)
                                                      .eigenvalues()
                                                      .minCoeff()));
  if (!(thinnest >= 1.0)) {
    return "the features lie on a line in the image (RMS spread " + std::to_string(thinnest) +
           " px across it: the board is seen edge-on)";
  }
  return std::nullopt;
}

std::vector<Eigen::Vector3d> boardPointsTargetMm(const BoardSpec& board) {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<std::size_t>(board.cols * board.rows));
  const double s = board.spacing_mm;
  for (int r = 0; r < board.rows; ++r)
    for (int c = 0; c < board.cols; ++c) {
      const double x = board.type == BoardType::kAsymmetricCircles ? (2 * c + r % 2) * s : c * s;
      pts.emplace_back(x, r * s, 0.0);
    }
  return pts;
}

double subpixPresmoothSigmaPx(double edge_sigma_px, const BoardDetectionOptions& options) {
  const double b = options.subpix_band_limit_sigma_px;
  return std::sqrt(std::max(0.0, b * b - edge_sigma_px * edge_sigma_px));
}

namespace {

/// cornerSubPix half window for a detected chessboard: a fraction of the smallest distance
/// between neighbouring corners (row-major grid of cols x rows), so that the window never
/// reaches the next corner and grows with the squares' size in the image; at least
/// `min_half_px` (the smoothed edge's gradient must fit in).
int subpixHalfWindow(const std::vector<cv::Point2f>& corners, const BoardSpec& board,
                     const BoardDetectionOptions& options, int min_half_px) {
  if (options.subpix_half_window_px > 0) return options.subpix_half_window_px;
  double min_spacing = 1e300;
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      const cv::Point2f& p = corners[static_cast<std::size_t>(r * board.cols + c)];
      if (c + 1 < board.cols) {
        min_spacing = std::min(min_spacing, static_cast<double>(cv::norm(
                                                p - corners[static_cast<std::size_t>(r * board.cols + c + 1)])));
      }
      if (r + 1 < board.rows) {
        min_spacing = std::min(min_spacing, static_cast<double>(cv::norm(
                                                p - corners[static_cast<std::size_t>((r + 1) * board.cols + c)])));
      }
    }
  }
  const int w = std::max(static_cast<int>(std::floor(options.subpix_window_fraction * min_spacing)),
                         min_half_px);
  return std::clamp(w, 3, std::max(3, options.subpix_max_half_window_px));
}

/// Bilinear sample at (x, y), pixel centres at integer coordinates; NaN outside the image.
double sampleBilinear(const ImageView& image, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.width || y0 + 1 >= image.height) return std::nan("");
  const double ax = x - fx, ay = y - fy;
  const std::uint8_t* r0 = image.data + static_cast<std::ptrdiff_t>(y0) * image.stride_bytes;
  const std::uint8_t* r1 = r0 + image.stride_bytes;
  const double top = (1.0 - ax) * r0[x0] + ax * r0[x0 + 1];
  const double bottom = (1.0 - ax) * r1[x0] + ax * r1[x0 + 1];
  return (1.0 - ay) * top + ay * bottom;
}

/// Position (along the profile, in samples) where y crosses `level`, searching outward from
/// index `from` in direction `dir` (+1 or -1); linear between samples. NaN when it does not.
double crossingFrom(const std::vector<double>& y, int from, int dir, double level) {
  for (int k = from; k + dir >= 0 && k + dir < static_cast<int>(y.size()); k += dir) {
    const double a = y[static_cast<std::size_t>(k)], b = y[static_cast<std::size_t>(k + dir)];
    if ((a - level) * (b - level) <= 0.0 && a != b) return k + dir * (level - a) / (b - a);
  }
  return std::nan("");
}

/// Edge spread (1-sigma, px) of one square edge from corner p to corner q (see the header).
std::optional<double> edgeSigmaPx(const ImageView& image, const Eigen::Vector2d& p,
                                  const Eigen::Vector2d& q) {
  constexpr double kStep = 0.25;        // across the edge, px
  constexpr double kBilinearVar = 1.0 / 6.0;  // the bilinear sampling's own spread, px^2
  const double length = (q - p).norm();
  if (!(length >= 8.0)) return std::nullopt;
  const Eigen::Vector2d d = (q - p) / length;
  const Eigen::Vector2d n(-d.y(), d.x());
  const double half = 0.3 * length;
  const int count = 2 * static_cast<int>(std::floor(half / kStep)) + 1;
  std::vector<double> profile(static_cast<std::size_t>(count), 0.0);
  int lines = 0;
  for (double t = 0.3 * length; t <= 0.7 * length; t += 1.0) {
    const Eigen::Vector2d c = p + t * d;
    bool inside = true;
    for (int k = 0; k < count && inside; ++k) {
      const Eigen::Vector2d x = c + n * ((k - count / 2) * kStep);
      const double v = sampleBilinear(image, x.x(), x.y());
      inside = std::isfinite(v);
      if (inside) profile[static_cast<std::size_t>(k)] += v;
    }
    if (!inside) return std::nullopt;
    ++lines;
  }
  if (lines < 3) return std::nullopt;
  // Plateaus: the outer 15 % of the profile on each side.
  const int outer = std::max(2, count * 15 / 100);
  double lo = 0.0, hi = 0.0;
  for (int k = 0; k < outer; ++k) {
    lo += profile[static_cast<std::size_t>(k)];
    hi += profile[static_cast<std::size_t>(count - 1 - k)];
  }
  lo /= outer;
  hi /= outer;
  if (std::abs(hi - lo) < 10.0 * lines) return std::nullopt;  // under 10 DN of contrast
  std::vector<double> y(profile.size());
  for (std::size_t k = 0; k < y.size(); ++k) y[k] = (profile[k] - lo) / (hi - lo);
  // The 50 % crossing nearest the middle, then the 25 % and 75 % crossings outward from it.
  const int mid = count / 2;
  const double right = crossingFrom(y, mid, +1, 0.5), left = crossingFrom(y, mid, -1, 0.5);
  double c50 = right;
  if (!std::isfinite(c50) || (std::isfinite(left) && mid - left < right - mid)) c50 = left;
  if (!std::isfinite(c50)) return std::nullopt;
  const int k50 = static_cast<int>(std::lround(c50));
  const double s25 = crossingFrom(y, k50, -1, 0.25), s75 = crossingFrom(y, k50, +1, 0.75);
  if (!std::isfinite(s25) || !std::isfinite(s75) || s75 <= s25) return std::nullopt;
  const double sigma = (s75 - s25) * kStep / 1.3490;
  return std::sqrt(std::max(0.0, sigma * sigma - kBilinearVar));
}

/// A ChArUco board: the identified corners, numbered by their ids; the view counts with at least
/// board.min_corners of them.
BoardDetection detectCharuco(const ImageView& image, const BoardSpec& board) {
  BoardDetection out;
  const CharucoCorners found = detectCharucoCorners(image, board);
  const int n = static_cast<int>(found.ids.size());
  if (found.markers == 0) {
    out.problem = ViewProblem::kNotFound;
    out.reason = "not found: no marker of " + board.dictionary + " in the image";
    return out;
  }
  if (n < board.min_corners) {
    out.problem = ViewProblem::kWrongCount;
    out.reason = "wrong count: " + std::to_string(n) + " ChArUco corners identified (from " +
                 std::to_string(found.markers) + " markers), min_corners is " +
                 std::to_string(board.min_corners);
    return out;
  }
  out.features_px = found.corners_px;
  out.feature_ids = found.ids;
  if (auto why = degenerateFeatures(out.features_px, board)) {
    out.problem = ViewProblem::kDegenerate;
    out.reason = "degenerate: " + *why;
    out.features_px.clear();
    out.feature_ids.clear();
    return out;
  }
  out.found = true;
  return out;
}

}  // namespace

std::optional<double> measureChessboardEdgeSigmaPx(const ImageView& image,
                                                   const std::vector<Eigen::Vector2d>& corners_px,
                                                   int cols, int rows) {
  if (cols < 2 || rows < 2 || corners_px.size() != static_cast<std::size_t>(cols * rows)) {
    return std::nullopt;
  }
  // Every edge between neighbouring corners, thinned to at most about 48 evenly spread ones.
  const int edges = (cols - 1) * rows + cols * (rows - 1);
  const int stride = std::max(1, edges / 48);
  std::vector<double> sigmas;
  int e = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector2d& p = corners_px[static_cast<std::size_t>(r * cols + c)];
      for (int dir = 0; dir < 2; ++dir) {
        const int c2 = c + (dir == 0), r2 = r + (dir == 1);
        if (c2 >= cols || r2 >= rows) continue;
        if (e++ % stride != 0) continue;
        const auto s = edgeSigmaPx(image, p, corners_px[static_cast<std::size_t>(r2 * cols + c2)]);
        if (s) sigmas.push_back(*s);
      }
    }
  }
  if (sigmas.size() < 4) return std::nullopt;
  std::nth_element(sigmas.begin(), sigmas.begin() + static_cast<std::ptrdiff_t>(sigmas.size() / 2),
                   sigmas.end());
  return sigmas[sigmas.size() / 2];
}

BoardDetection detectBoard(const ImageView& image, const BoardSpec& board,
                           const BoardDetectionOptions& options) {
  BoardDetection out;
  if (board.cols < 2 || board.rows < 2) {
    out.problem = ViewProblem::kNotFound;
    out.reason = "not found: the board must have at least 2 x 2 features";
    return out;
  }
  if (image.data == nullptr || image.width <= 0 || image.height <= 0) {
    out.problem = ViewProblem::kNotFound;
    out.reason = "not found: empty image";
    return out;
  }
  if (board.type == BoardType::kCharuco) return detectCharuco(image, board);
  const cv::Mat img = wrap(image);
  const cv::Size pattern(board.cols, board.rows);
  std::vector<cv::Point2f> raw;
  bool found = false;
  if (board.type == BoardType::kChessboard) {
    if (options.use_sector_based) {
      if (std::min(img.cols, img.rows) >= options.sector_based_half_resolution_min_px) {
        cv::Mat half;
        cv::resize(img, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
        found = cv::findChessboardCornersSB(half, pattern, raw, 0);
        // Pixel centres: full-resolution u = 2 u_half + 0.5 (INTER_AREA averages 2 x 2 blocks).
        for (cv::Point2f& p : raw) p = cv::Point2f(2.f * p.x + 0.5f, 2.f * p.y + 0.5f);
      }
      if (!found) found = cv::findChessboardCornersSB(img, pattern, raw, 0);
    }
    if (!found && options.fallback_classic) {
      // FAST_CHECK: an image without the whole board (cut off, blank) fails in milliseconds
      // instead of tens of seconds of quad search.
      found = cv::findChessboardCorners(img, pattern, raw,
                                        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE |
                                            cv::CALIB_CB_FAST_CHECK);
    }
    if (found && raw.size() == static_cast<std::size_t>(board.cols * board.rows)) {
      // Settings from the image itself (see BoardDetectionOptions): its edge spread sets the
      // pre-smoothing, the smoothed spread and the corner spacing set the window.
      std::vector<Eigen::Vector2d> approx;
      approx.reserve(raw.size());
      for (const cv::Point2f& p : raw) approx.emplace_back(p.x, p.y);
      const std::optional<double> edge =
          measureChessboardEdgeSigmaPx(image, approx, board.cols, board.rows);
      out.edge_sigma_px = edge.value_or(0.0);
      double presmooth = options.subpix_presmooth_sigma_px;
      if (presmooth < 0.0) presmooth = subpixPresmoothSigmaPx(out.edge_sigma_px, options);
      const double smoothed_spread =
          std::sqrt(out.edge_sigma_px * out.edge_sigma_px + presmooth * presmooth);
      const int w = subpixHalfWindow(raw, board, options,
                                     static_cast<int>(std::ceil(3.0 * smoothed_spread)));
      out.presmooth_sigma_px = presmooth;
      out.subpix_half_window_px = w;
      cv::Mat smoothed;
      if (presmooth > 0.0) cv::GaussianBlur(img, smoothed, cv::Size(), presmooth);
      cv::cornerSubPix(
          smoothed.empty() ? img : smoothed, raw, cv::Size(w, w), cv::Size(-1, -1),
          cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    }
  } else {
    // A new buffer: assigning the expression to a header of `img` would write into the caller's
    // (const) image.
    const cv::Mat src = board.inverted ? cv::Mat(cv::Scalar(255) - img) : img;
    const int flags = board.type == BoardType::kCircles ? cv::CALIB_CB_SYMMETRIC_GRID
                                                        : cv::CALIB_CB_ASYMMETRIC_GRID;
    found = cv::findCirclesGrid(src, pattern, raw, flags);
    // The clustering finder succeeds on some layouts the default one misses (and vice versa).
    if (!found) found = cv::findCirclesGrid(src, pattern, raw, flags | cv::CALIB_CB_CLUSTERING);
  }
  const std::size_t expected = static_cast<std::size_t>(board.cols * board.rows);
  if (found && raw.size() != expected) {
    out.problem = ViewProblem::kWrongCount;
    out.reason = "wrong count: the detector returned " + std::to_string(raw.size()) +
                 " features, the board has " + std::to_string(expected);
    return out;
  }
  if (!found) {
    out.problem = ViewProblem::kNotFound;
    out.reason = "not found: no " + std::to_string(board.cols) + " x " +
                 std::to_string(board.rows) + " " + boardTypeText(board.type) +
                 " in the image (is the whole board in view, and is its size right?)";
    return out;
  }
  std::vector<Eigen::Vector2d> features;
  features.reserve(raw.size());
  for (const cv::Point2f& p : raw) features.emplace_back(p.x, p.y);
  canonicalize(img, board, std::move(features), out);
  if (out.found) {
    if (auto why = degenerateFeatures(out.features_px, board)) {
      out.found = false;
      out.problem = ViewProblem::kDegenerate;
      out.reason = "degenerate: " + *why;
      out.features_px.clear();
    }
  }
  return out;
}

namespace {

cv::Mat cameraMatrixOf(const CameraModel& c) {
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  K.at<double>(0, 0) = c.fx;
  K.at<double>(1, 1) = c.fy;
  K.at<double>(0, 2) = c.cx;
  K.at<double>(1, 2) = c.cy;
  return K;
}

cv::Mat distortionOf(const CameraModel& c) {
  const int n = c.distortionCount();
  cv::Mat d(n, 1, CV_64F);
  for (int i = 0; i < n; ++i) d.at<double>(i) = c.distortion[static_cast<std::size_t>(i)];
  return d;
}

/// RMS reprojection error (both axes together, OpenCV's per-view form) of one view.
double viewRms(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img,
               const cv::Mat& K, const cv::Mat& dist, const cv::Mat& rvec, const cv::Mat& tvec,
               double* sum_sq = nullptr) {
  std::vector<cv::Point2f> projected;
  cv::projectPoints(obj, rvec, tvec, K, dist, projected);
  double s = 0.0;
  for (std::size_t i = 0; i < img.size(); ++i) {
    const cv::Point2f d = img[i] - projected[i];
    s += static_cast<double>(d.x) * d.x + static_cast<double>(d.y) * d.y;
  }
  if (sum_sq) *sum_sq += s;
  return std::sqrt(s / static_cast<double>(std::max<std::size_t>(1, img.size())));
}

/// Pose of a planar board with known intrinsics: IPPE (or refining `rvec`, `tvec` when
/// `use_guess`), then Levenberg-Marquardt on the reprojection error.
bool solveBoardPose(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img,
                    const cv::Mat& K, const cv::Mat& dist, cv::Mat& rvec, cv::Mat& tvec,
                    bool use_guess) {
  try {
    if (!use_guess) {
      if (!cv::solvePnP(obj, img, K, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return false;
    }
    cv::solvePnPRefineLM(obj, img, K, dist, rvec, tvec);
  } catch (const cv::Exception&) {
    return false;
  }
  return cv::checkRange(rvec) && cv::checkRange(tvec) && tvec.at<double>(2) > 0.0;
}

/// Inverse-variance mean of an estimate and a prior, when both have a sigma.
void combineWithPrior(double& value, double& sigma, double prior, double prior_sigma) {
  if (!(sigma > 0.0) || !(prior_sigma > 0.0)) return;
  const double w = 1.0 / (sigma * sigma), wp = 1.0 / (prior_sigma * prior_sigma);
  value = (w * value + wp * prior) / (w + wp);
  sigma = 1.0 / std::sqrt(w + wp);
}

}  // namespace

CameraCalibrationResult calibrateCameraFromDetections(std::span<const ViewFeatures> views,
                                                      const BoardSpec& board, int width, int height,
                                                      const CameraCalibrationOptions& options) {
  CameraCalibrationResult result;
  const std::vector<Eigen::Vector3d> layout = boardPointsTargetMm(board);
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::size_t> used;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const std::vector<int>& ids = views[k].feature_ids;
    if (!ids.empty()) {
      // A partial view (ChArUco): each feature's id is its index into the layout.
      std::string why;
      if (ids.size() != views[k].features_px.size()) {
        why = std::to_string(ids.size()) + " ids for " +
              std::to_string(views[k].features_px.size()) + " features";
      } else if (static_cast<int>(ids.size()) < std::max(4, board.min_corners)) {
        why = std::to_string(ids.size()) + " corners, min_corners is " +
              std::to_string(std::max(4, board.min_corners));
      }
      for (std::size_t i = 0; why.empty() && i < ids.size(); ++i) {
        if (ids[i] < 0 || ids[i] >= static_cast<int>(layout.size()) ||
            (i > 0 && ids[i] <= ids[i - 1])) {
          why = "corner ids must be ascending and below " + std::to_string(layout.size());
        }
      }
      if (!why.empty()) {
        result.skipped.push_back({views[k].view, "wrong count: " + why, ViewProblem::kWrongCount});
        continue;
      }
    } else if (views[k].features_px.size() != layout.size()) {
      result.skipped.push_back({views[k].view,
                                "wrong count: " + std::to_string(views[k].features_px.size()) +
                                    " features, the board has " + std::to_string(layout.size()),
                                ViewProblem::kWrongCount});
      continue;
    }
    if (auto why = degenerateFeatures(views[k].features_px, board)) {
      result.skipped.push_back({views[k].view, "degenerate: " + *why, ViewProblem::kDegenerate});
      continue;
    }
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    for (std::size_t i = 0; i < views[k].features_px.size(); ++i) {
      const Eigen::Vector3d& P =
          layout[ids.empty() ? i : static_cast<std::size_t>(ids[i])];
      obj.emplace_back(static_cast<float>(P.x()), static_cast<float>(P.y()), 0.f);
      img.emplace_back(static_cast<float>(views[k].features_px[i].x()),
                       static_cast<float>(views[k].features_px[i].y()));
    }
    object_points.push_back(std::move(obj));
    image_points.push_back(std::move(img));
    used.push_back(k);
  }
  // Known intrinsics need one view (a pose per view); Zhang's method needs min_views.
  const int need = options.fixed_camera ? 1 : std::max(1, options.min_views);
  if (static_cast<int>(used.size()) < need) {
    result.too_few_views = true;
    result.usable_views = static_cast<int>(used.size());
    result.views_needed = need;
    result.reason = tooFewViewsReason(result, static_cast<int>(views.size()));
    return result;
  }

  CameraModel& cam = result.camera;
  std::vector<cv::Mat> rvecs, tvecs;
  std::vector<double> per_view_rms(used.size(), 0.0);
  double rms = 0.0;
  if (options.fixed_camera) {
    // Known intrinsics: one pose per view.
    cam = *options.fixed_camera;
    if (cam.width != width || cam.height != height) {
      result.reason = "the known camera is " + std::to_string(cam.width) + "x" +
                      std::to_string(cam.height) + ", the images are " + std::to_string(width) +
                      "x" + std::to_string(height);
      return result;
    }
    result.intrinsics_fixed = true;
    const cv::Mat K = cameraMatrixOf(cam), dist = distortionOf(cam);
    double sum_sq = 0.0;
    std::size_t points = 0;
    rvecs.resize(used.size());
    tvecs.resize(used.size());
    for (std::size_t u = 0; u < used.size(); ++u) {
      if (!solveBoardPose(object_points[u], image_points[u], K, dist, rvecs[u], tvecs[u], false)) {
        result.reason = "view " + std::to_string(views[used[u]].view) +
                        ": no board pose with the known intrinsics (cv::solvePnP failed)";
        return result;
      }
      per_view_rms[u] =
          viewRms(object_points[u], image_points[u], K, dist, rvecs[u], tvecs[u], &sum_sq);
      points += image_points[u].size();
    }
    rms = std::sqrt(sum_sq / static_cast<double>(std::max<std::size_t>(1, points)));
  } else {
    const DistortionModel model =
        options.prior ? options.prior->camera.distortion_model : options.distortion_model;
    const bool rational = model == DistortionModel::kRational8;
    int flags = 0;
    if (rational) flags |= cv::CALIB_RATIONAL_MODEL;
    if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
    if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
    const std::array<bool, 8>& fd = options.fix_distortion;
    if (fd[0]) flags |= cv::CALIB_FIX_K1;
    if (fd[1]) flags |= cv::CALIB_FIX_K2;
    if (fd[2] || fd[3]) flags |= cv::CALIB_FIX_TANGENT_DIST;
    if (options.fix_k3 || fd[4]) flags |= cv::CALIB_FIX_K3;
    if (fd[5]) flags |= cv::CALIB_FIX_K4;
    if (fd[6]) flags |= cv::CALIB_FIX_K5;
    if (fd[7]) flags |= cv::CALIB_FIX_K6;
    if (options.fix_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F), dist;
    if (options.prior) {
      flags |= cv::CALIB_USE_INTRINSIC_GUESS;
      K = cameraMatrixOf(options.prior->camera);
      dist = cv::Mat::zeros(rational ? 8 : 5, 1, CV_64F);
      const cv::Mat d = distortionOf(options.prior->camera);
      for (int i = 0; i < std::min(dist.rows, d.rows); ++i) dist.at<double>(i) = d.at<double>(i);
    }
    cv::Mat sigma_intrinsics, sigma_extrinsics, per_view;
    try {
      rms = cv::calibrateCamera(  // the overload Python calls calibrateCameraExtended
          object_points, image_points, cv::Size(width, height), K, dist, rvecs, tvecs,
          sigma_intrinsics, sigma_extrinsics, per_view, flags,
          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, options.max_iterations,
                           DBL_EPSILON));
    } catch (const cv::Exception& e) {
      result.reason = std::string("cv::calibrateCamera failed: ") + e.what();
      return result;
    }
    cam.width = width;
    cam.height = height;
    cam.fx = K.at<double>(0, 0);
    cam.fy = K.at<double>(1, 1);
    cam.cx = K.at<double>(0, 2);
    cam.cy = K.at<double>(1, 2);
    cam.skew = 0.0;
    cam.distortion_model = model;
    cam.distortion.fill(0.0);
    const int n_dist = std::min<int>(rational ? 8 : 5, static_cast<int>(dist.total()));
    for (int i = 0; i < n_dist; ++i)
      cam.distortion[static_cast<std::size_t>(i)] = dist.at<double>(i);
    if (sigma_intrinsics.total() >= 4) {
      result.fx_sigma_px = sigma_intrinsics.at<double>(0);
      result.fy_sigma_px = sigma_intrinsics.at<double>(1);
      result.cx_sigma_px = sigma_intrinsics.at<double>(2);
      result.cy_sigma_px = sigma_intrinsics.at<double>(3);
      for (int i = 0; i < n_dist && 4 + i < static_cast<int>(sigma_intrinsics.total()); ++i)
        result.distortion_sigma[static_cast<std::size_t>(i)] = sigma_intrinsics.at<double>(4 + i);
    }
    for (std::size_t u = 0; u < used.size(); ++u) per_view_rms[u] = per_view.at<double>(static_cast<int>(u));
    if (options.prior) {
      // Combine with the prior per parameter, then re-solve the poses with the result.
      const CameraPrior& p = *options.prior;
      combineWithPrior(cam.fx, result.fx_sigma_px, p.camera.fx, p.fx_sigma_px);
      combineWithPrior(cam.fy, result.fy_sigma_px, p.camera.fy, p.fy_sigma_px);
      combineWithPrior(cam.cx, result.cx_sigma_px, p.camera.cx, p.cx_sigma_px);
      combineWithPrior(cam.cy, result.cy_sigma_px, p.camera.cy, p.cy_sigma_px);
      for (int i = 0; i < n_dist; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        combineWithPrior(cam.distortion[k], result.distortion_sigma[k], p.camera.distortion[k],
                         p.distortion_sigma[k]);
      }
      const cv::Mat K2 = cameraMatrixOf(cam), dist2 = distortionOf(cam);
      double sum_sq = 0.0;
      std::size_t points = 0;
      for (std::size_t u = 0; u < used.size(); ++u) {
        solveBoardPose(object_points[u], image_points[u], K2, dist2, rvecs[u], tvecs[u], true);
        per_view_rms[u] =
            viewRms(object_points[u], image_points[u], K2, dist2, rvecs[u], tvecs[u], &sum_sq);
        points += image_points[u].size();
      }
      rms = std::sqrt(sum_sq / static_cast<double>(std::max<std::size_t>(1, points)));
    }
  }
  result.rms_px = rms;

  std::vector<int> turn_step;
  std::vector<std::optional<Eigen::Isometry3d>> poses;
  for (std::size_t u = 0; u < used.size(); ++u) {
    const ViewFeatures& v = views[used[u]];
    CalibratedView cv_view;
    cv_view.view = v.view;
    cv_view.target = v.target;
    cv::Mat R;
    cv::Rodrigues(rvecs[u], R);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) cv_view.T_cam_target.linear()(r, c) = R.at<double>(r, c);
      cv_view.T_cam_target.translation()(r) = tvecs[u].at<double>(r);
    }
    cv_view.rms_px = per_view_rms[u];
    cv_view.features_px = v.features_px;
    cv_view.feature_ids = v.feature_ids;
    result.views.push_back(std::move(cv_view));
    turn_step.push_back(v.ambiguous_90 ? 1 : v.ambiguous_180 ? 2 : 4);
    poses.push_back(v.T_base_end);
  }
  if (std::string why; !makeNumberingConsistent(board, turn_step, result.views, poses, why)) {
    result.reason = why;
    result.numbering_inconsistent = true;
    return result;
  }
  result.valid = cam.isValid();
  if (!result.valid) result.reason = "calibration gave invalid intrinsics";
  return result;
}

CameraCalibrationResult calibrateCamera(std::span<const CalibrationImage> images,
                                        const BoardSpec& board,
                                        const CameraCalibrationOptions& options) {
  std::vector<ViewFeatures> detected;
  std::vector<SkippedView> skipped;
  int width = 0, height = 0;
  for (const CalibrationImage& im : images) {
    if (width == 0 && im.image.width > 0) {
      width = im.image.width;
      height = im.image.height;
    }
    if (im.image.width != width || im.image.height != height) {
      skipped.push_back({im.view, "image size: differs from the first image's",
                         ViewProblem::kImageSize});
      continue;
    }
    BoardDetection d = detectBoard(im.image, board, options.detection);
    if (!d.found) {
      skipped.push_back({im.view, d.reason, d.problem});
      continue;
    }
    detected.push_back({im.view, im.target, im.T_base_end, std::move(d.features_px),
                        d.ambiguous_180, d.ambiguous_90, std::move(d.feature_ids)});
  }
  CameraCalibrationResult result =
      calibrateCameraFromDetections(detected, board, width, height, options);
  result.skipped.insert(result.skipped.begin(), skipped.begin(), skipped.end());
  if (result.too_few_views) {
    result.reason = tooFewViewsReason(result, static_cast<int>(images.size()));
  }
  return result;
}

}  // namespace lscan::calib

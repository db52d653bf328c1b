#include "registration/model_symmetry.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace lscan::registration {
namespace {

/// Rotation by `angle_rad` about the line through `point` along unit `axis` (model frame).
Eigen::Isometry3d rotationAbout(const Eigen::Vector3d& axis, const Eigen::Vector3d& point,
                                double angle_rad) {
  Eigen::Isometry3d S = Eigen::Isometry3d::Identity();
  S.linear() = Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix();
  S.translation() = point - S.linear() * point;
  return S;
}

bool sameMotion(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double mm) {
  return (a.linear() - b.linear()).norm() < 1e-3 && (a.translation() - b.translation()).norm() < mm;
}

bool contains(const std::vector<Eigen::Isometry3d>& group, const Eigen::Isometry3d& S, double mm) {
  return std::any_of(group.begin(), group.end(),
                     [&](const Eigen::Isometry3d& g) { return sameMotion(g, S, mm); });
}

}  // namespace

std::string ModelSymmetry::name() const {
  if (axial) return S_model_model.size() > 1 ? "axial + flip" : "axial";
  return S_model_model.size() > 1 ? "discrete" : "none";
}

double selfMatchShare(const RegistrationModel& model, const Eigen::Isometry3d& S,
                      const SymmetryOptions& options) {
  const auto& points = model.points_mm();
  const auto& normals = model.normals();
  const double tolerance =
      options.tolerance_mm > 0.0 ? options.tolerance_mm : 2.0 * model.spacing_mm();
  const double near_mm = std::max(3.0 * tolerance, 3.0 * model.spacing_mm());
  const std::size_t stride =
      std::max<std::size_t>(1, points.size() / static_cast<std::size_t>(std::max(1, options.sample_points)));
  const double min_cos = std::cos(30.0 * std::numbers::pi / 180.0);
  std::size_t tested = 0, matched = 0;
  for (std::size_t i = 0; i < points.size(); i += stride) {
    ++tested;
    const Eigen::Vector3d q = S * points[i];
    const int j = model.closestPoint(q);
    if (j < 0) continue;
    const auto k = static_cast<std::size_t>(j);
    const Eigen::Vector3d d = q - points[k];
    if (d.norm() > near_mm) continue;
    if (std::abs(normals[k].dot(d)) > tolerance) continue;
    if (normals[k].dot(S.linear() * normals[i]) < min_cos && d.norm() > model.spacing_mm())
      continue;  // a facing surface, unless at an edge (its closest sample on the next face)
    ++matched;
  }
  return tested > 0 ? static_cast<double>(matched) / static_cast<double>(tested) : 0.0;
}

ModelSymmetry detectSymmetry(const RegistrationModel& model, const SymmetryOptions& options) {
  ModelSymmetry symmetry;
  const Eigen::Vector3d c = model.centroid_mm();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : model.points_mm()) scatter += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  std::vector<Eigen::Vector3d> axes;
  // The model frame's axes first (a CAD model's symmetry axes usually are); a principal axis
  // within 2 deg of one is the same axis (its direction is blurred by the sampling), and
  // testing both would close the group over the small turn between them.
  for (const Eigen::Vector3d& a :
       {Eigen::Vector3d(Eigen::Vector3d::UnitX()), Eigen::Vector3d(Eigen::Vector3d::UnitY()),
        Eigen::Vector3d(Eigen::Vector3d::UnitZ()), Eigen::Vector3d(eig.eigenvectors().col(0)),
        Eigen::Vector3d(eig.eigenvectors().col(1)), Eigen::Vector3d(eig.eigenvectors().col(2))}) {
    if (std::none_of(axes.begin(), axes.end(), [&](const Eigen::Vector3d& b) {
          return std::abs(a.dot(b)) > std::cos(2.0 * std::numbers::pi / 180.0);
        }))
      axes.push_back(a.normalized());
  }
  const auto matches = [&](const Eigen::Isometry3d& S) {
    return selfMatchShare(model, S, options) >= options.min_share;
  };
  const double two_pi = 2.0 * std::numbers::pi;
  const double motion_mm = std::max(1e-3, model.spacing_mm());
  // Continuous axis first (the first one found; a sphere's would be every axis: not handled).
  for (const Eigen::Vector3d& a : axes) {
    if (matches(rotationAbout(a, c, 0.137 * two_pi)) &&
        matches(rotationAbout(a, c, 0.291 * two_pi)) &&
        matches(rotationAbout(a, c, 0.43 * two_pi))) {
      symmetry.axial = true;
      symmetry.axis_model = a;
      // The point of the axis nearest to the model frame's origin.
      symmetry.point_model_mm = c - a * a.dot(c);
      break;
    }
  }
  std::vector<Eigen::Isometry3d> generators;
  for (const Eigen::Vector3d& a : axes) {
    if (symmetry.axial) {
      if (std::abs(a.dot(symmetry.axis_model)) > 1e-3) continue;  // flips only
      const Eigen::Isometry3d flip = rotationAbout(a, c, std::numbers::pi);
      if (matches(flip)) {
        symmetry.S_model_model.push_back(flip);
        break;
      }
      continue;
    }
    for (int k = std::max(2, options.max_order); k >= 2; --k) {
      const Eigen::Isometry3d S = rotationAbout(a, c, two_pi / k);
      if (!matches(S)) continue;
      for (int j = 1; j < k; ++j) generators.push_back(rotationAbout(a, c, two_pi * j / k));
      break;
    }
  }
  if (symmetry.axial) return symmetry;
  // The group: the identity, the generators and their products (closed; at most 48 elements).
  std::vector<Eigen::Isometry3d>& group = symmetry.S_model_model;
  for (const Eigen::Isometry3d& g : generators) {
    if (!contains(group, g, motion_mm)) group.push_back(g);
  }
  for (bool grown = true; grown && group.size() < 48;) {
    grown = false;
    const std::size_t n = group.size();
    for (std::size_t i = 0; i < n && group.size() < 48; ++i) {
      for (std::size_t j = 0; j < n && group.size() < 48; ++j) {
        Eigen::Isometry3d g = group[i] * group[j];
        g.linear() = Eigen::Quaterniond(g.linear()).normalized().toRotationMatrix();
        if (!contains(group, g, motion_mm) && matches(g)) {
          group.push_back(g);
          grown = true;
        }
      }
    }
  }
  return symmetry;
}

Eigen::Isometry3d canonicalPose(const ModelSymmetry& symmetry,
                                const Eigen::Isometry3d& T_base_object) {
  Eigen::Isometry3d best = T_base_object;
  double best_trace = -4.0;
  for (const Eigen::Isometry3d& S : symmetry.S_model_model) {
    Eigen::Isometry3d T = T_base_object * S;
    if (symmetry.axial) {
      // trace(R Rot(a, t)) = cos t (tr R - a'Ra) + sin t tr(R [a]x) + a'Ra: largest at
      // t = atan2(tr(R [a]x), tr R - a'Ra).
      const Eigen::Matrix3d& R = T.linear();
      const Eigen::Vector3d& a = symmetry.axis_model;
      Eigen::Matrix3d ax;
      ax << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
      const double angle = std::atan2((R * ax).trace(), R.trace() - a.dot(R * a));
      T = T * rotationAbout(a, symmetry.point_model_mm, angle);
    }
    const double trace = T.linear().trace();
    if (trace > best_trace + 1e-12) {
      best_trace = trace;
      best = T;
    }
  }
  best.linear() = Eigen::Quaterniond(best.linear()).normalized().toRotationMatrix();
  return best;
}

SymmetricDifference differenceUpToSymmetry(const ModelSymmetry& symmetry,
                                           const Eigen::Isometry3d& T_a,
                                           const Eigen::Isometry3d& T_b,
                                           const Eigen::Vector3d& centre_model_mm) {
  SymmetricDifference best{1e300, 1e300};
  for (const Eigen::Isometry3d& S : symmetry.S_model_model) {
    const Eigen::Isometry3d T = T_b * S;
    SymmetricDifference d;
    if (symmetry.axial) {
      const Eigen::Vector3d& p = symmetry.point_model_mm;
      const Eigen::Vector3d& a = symmetry.axis_model;
      d.translation_mm = (T_a * p - T * p).norm();
      const Eigen::Vector3d ua = T_a.linear() * a, ub = T.linear() * a;
      d.rotation_rad = std::atan2(ua.cross(ub).norm(), ua.dot(ub));
    } else {
      d.translation_mm = (T_a * centre_model_mm - T * centre_model_mm).norm();
      d.rotation_rad = Eigen::AngleAxisd(T_a.linear().transpose() * T.linear()).angle();
    }
    if (d.rotation_rad + 1e-3 * d.translation_mm < best.rotation_rad + 1e-3 * best.translation_mm)
      best = d;
  }
  return best;
}

}  // namespace lscan::registration

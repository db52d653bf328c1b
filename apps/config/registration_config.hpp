#pragma once
/// config/registration.yaml -> the option structs of pose measurement (registration/). Every key is
/// optional; a missing key keeps the struct's default. Strict: an unknown key, a value of the wrong
/// type or out of its range is an InputError naming the file, line, key and allowed range.
///
/// Sections (docs/formats.md, "Configuration files"):
///   model:             registration::RegistrationModelOptions (closest-point grid)
///   sampling:          registration::SurfaceSamplingOptions (the model cloud from the mesh)
///   icp:               registration::IcpOptions; also used as global_alignment.icp
///   global_alignment:  registration::GlobalAlignmentOptions without its icp member
///   support:           apps::SupportPlaneOptions (the support plane removed before registering)
///   covariance:        registration::RobotPoseNoise (the robot's pose noise in each measured
///                      pose's covariance, registration/pose_covariance.hpp)
///   symmetry:          source: auto (detected from the model) or none

#include <filesystem>
#include <string>
#include <vector>

#include "apps/config/config_entry.hpp"
#include "apps/pose_measurement.hpp"
#include "registration/global_alignment.hpp"
#include "registration/icp.hpp"
#include "registration/model_sampling.hpp"
#include "registration/pose_covariance.hpp"
#include "registration/registration_model.hpp"

namespace lscan::apps {

struct RegistrationConfig {
  registration::RegistrationModelOptions model;
  registration::SurfaceSamplingOptions sampling;
  registration::IcpOptions icp;
  /// Its .icp always equals `icp` after readRegistrationConfig (one ICP setting for both uses).
  registration::GlobalAlignmentOptions global_alignment;
  /// `plane: given` sets plane_given; normal_x/y/z and offset_mm are plane_base.
  SupportPlaneOptions support;
  /// The robot's reported-pose error in the pose covariance; the default is the joint
  /// refinement's stated robot accuracy (0.05 mm, 0.005 deg per axis) common to the sweep.
  registration::RobotPoseNoise robot_noise{0.05, 8.726646259971648e-05, 0.0, 0.0, 0.0};
  /// `symmetry: {source: auto | none}`: the model's symmetry detected or ignored.
  SymmetrySource symmetry = SymmetrySource::kAuto;
};

/// Reads a registration.yaml over the defaults. Throws InputError (file, line, key, reason).
RegistrationConfig readRegistrationConfig(const std::filesystem::path& path);

/// The same from YAML text; `file` names it in errors.
RegistrationConfig parseRegistrationConfig(const std::string& yaml_text, const std::string& file);

/// The effective configuration as YAML that parseRegistrationConfig reads back exactly
/// (doubles with 17 significant digits), every key present.
std::string registrationConfigYaml(const RegistrationConfig& config);

/// The same as one JSON object {"section": {"key": value, ...}, ...}.
std::string registrationConfigJson(const RegistrationConfig& config);

/// Every key with its value and allowed range, in file order.
std::vector<ConfigEntry> registrationConfigEntries(const RegistrationConfig& config);

}  // namespace lscan::apps

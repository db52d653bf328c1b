// The scene set on the twin, end to end (render -> frame pipeline -> pose measurement with no
// guess), short: support seen on one side with the sweep starting on the part, a box with a step
// and a boss on a narrow belt (the box turned upside down is no rival), clamps touching it, a
// neighbour beside it, the part beyond the laser line's end must register at the truth;
// nothing but clutter and a symmetric part must be refused; no pose is ever wrong.
#include "apps/experiment/scene_experiment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "calib/pose.hpp"

namespace lscan::experiment {
namespace {

TEST(SceneExperiment, SceneKindsRegisterOrAreRefusedAndNoPoseIsWrong) {
  const sim::Scenario scenario = sim::defaultScenario();
  calib::SensorModel sensor;
  sensor.camera = scenario.camera.model;
  sensor.laser_plane = scenario.laser.plane;
  sensor.T_end_cam = scenario.T_end_cam;
  std::vector<SceneKind> kinds;
  for (const SceneKind& k : standardSceneKinds()) {
    for (const char* name : {"belt-start-on-part", "belt-box", "clamps", "neighbour",
                             "line-end", "clutter-only", "cylinder"}) {
      if (k.name == name) kinds.push_back(k);
    }
  }
  ASSERT_EQ(kinds.size(), 7u);
  SceneExperimentOptions options;
  options.poses = 2;
  options.sweep_speed_mm_s = 150.0;
  options.seed = 5;
  const SceneExperimentResult r = runSceneExperiment(scenario, sensor, kinds, options);
  std::printf("%s", sceneExperimentText(r).c_str());
  ASSERT_EQ(r.trials.size(), 14u);
  EXPECT_EQ(r.wrong, 0);
  for (const SceneTrial& t : r.trials) {
    const SceneKind& k = kinds[static_cast<std::size_t>(t.kind)];
    SCOPED_TRACE(k.name + " #" + std::to_string(t.pose));
    EXPECT_GT(t.cloud_points, 1000);
    if (k.must_register) {
      ASSERT_TRUE(t.registered) << t.reason;
      EXPECT_LT(t.translation_error_mm, 0.5);
      EXPECT_LT(radToDeg(t.rotation_error_rad), 0.3);
      EXPECT_GT(t.coverage, 0.9);
    } else {
      EXPECT_FALSE(t.registered);
      EXPECT_FALSE(t.reason.empty());
    }
  }
  EXPECT_DOUBLE_EQ(r.registered_share, 1.0);
  const std::string json = sceneExperimentJson(r);
  EXPECT_NE(json.find("\"name\": \"clutter-only\""), std::string::npos);
  EXPECT_NE(json.find("\"wrong\": 0, \"seconds\""), std::string::npos);
}

TEST(SceneExperiment, StandardSetHasTheKindsTheBarsNeed) {
  const std::vector<SceneKind> kinds = standardSceneKinds();
  int must = 0, refuse = 0;
  for (const SceneKind& k : kinds) (k.must_register ? must : refuse)++;
  EXPECT_GE(must, 6);
  EXPECT_GE(refuse, 2);
  for (const char* name : {"platform", "belt-start-on-part", "pallet-edge", "clamps",
                           "neighbour", "cut-by-sweep", "line-end", "clutter-only", "sliver",
                           "cylinder"}) {
    EXPECT_TRUE(std::any_of(kinds.begin(), kinds.end(),
                            [&](const SceneKind& k) { return k.name == name; }))
        << name;
  }
}

}  // namespace
}  // namespace lscan::experiment

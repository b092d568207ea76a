// The built-in tasks' success rules (issue 30): a drawer knocked open or a cap hit by an arm
// link does not count, the drawer pulled open by its grasped handle and the cap held down by a
// fingertip do, and the random baseline, which passed the old rules, fails the new ones.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "sim/internal.h"
#include "sim/sim.h"

namespace d3p::sim {
namespace {

using internal::TaskAccess;

const int kDwellSubsteps = static_cast<int>(std::lround(0.2 / kPhysicsDt));

// Runs `c` from Reset(seed) until success or the cap, as sim eval does.
bool Rollout(Task& task, Controller& c, uint64_t seed) {
  task.Reset(seed, InitMode::kFixed);
  c.Reset();
  Observation o;
  while (task.steps() < task.max_steps() && !task.Success()) {
    task.Observe(&o);
    task.Step(c.Plan(o)[0]);
  }
  return task.Success();
}

// Replays the scripted expert's demo of `seed` until the task succeeds; returns whether it did.
bool ReplayExpertUntilSuccess(Task& task, uint64_t seed) {
  const DemoResult r = RunExpert(task, seed, InitMode::kFixed);
  task.Reset(seed, InitMode::kFixed);
  const dataset::Episode& ep = r.episode;
  for (int64_t f = 0; f < ep.num_frames && !task.Success(); ++f)
    task.Step(std::vector<float>(ep.action.begin() + f * kActionDim,
                                 ep.action.begin() + (f + 1) * kActionDim));
  return task.Success();
}

// Puts the saved qpos / qvel back after Reset(seed), recomputes the contacts, clears the latch.
void SetState(Task& task, uint64_t seed, const std::vector<double>& qpos,
              const std::vector<double>& qvel) {
  Task::Impl& t = TaskAccess::Get(task);
  task.Reset(seed, InitMode::kFixed);
  std::copy(qpos.begin(), qpos.end(), t.data->qpos);
  std::copy(qvel.begin(), qvel.end(), t.data->qvel);
  mj_forward(t.model, t.data);
  t.last_object_q = t.data->qpos[t.object_qpos];
  t.success = false;
}

TEST(BuiltinSuccess, RandomBaselinePassedTheOldRulesAndFailsTheNewOnes) {
  for (const std::string& name : BuiltinTaskNames()) {
    Task task(TaskOptions{name, 0});
    const Task::Impl& t = TaskAccess::Get(task);
    RandomController random(task.spec(), 1000);  // sim eval --baseline random's stream
    int old_rule = 0;
    for (uint64_t seed = 1000; seed < 1006; ++seed) {
      EXPECT_FALSE(Rollout(task, random, seed)) << name << " seed " << seed;
      old_rule += name == "open_drawer" ? t.max_open_m >= 0.15 : t.max_down_substeps > 0;
    }
    // Measured: the drawer knocked open >= 0.15 m in 5 of these 6 episodes, the cap pushed
    // down by an arm link in 3.
    EXPECT_GE(old_rule, 3) << name;
  }
}

TEST(BuiltinSuccess, AnOpenDrawerCountsOnlyWhenPulledByTheGraspedHandle) {
  Task task(TaskOptions{"open_drawer", 0});
  Task::Impl& t = TaskAccess::Get(task);
  // Open without a grasp: not success, even with the gripper commanded closed and the travel
  // counter set by hand.
  task.Reset(0, InitMode::kFixed);
  t.data->qpos[t.object_qpos] = 0.18;
  mj_forward(t.model, t.data);
  t.gripper_cmd = 0;
  t.grasped_travel_m = 0.17;
  t.UpdateSuccess();
  EXPECT_FALSE(task.Success());
  // The expert's grasp at the moment it succeeds.
  ASSERT_TRUE(ReplayExpertUntilSuccess(task, 0));
  EXPECT_GE(t.data->qpos[t.object_qpos], 0.15);
  EXPECT_GE(t.grasped_travel_m, 0.10);
  const std::vector<double> qpos(t.data->qpos, t.data->qpos + t.model->nq);
  const std::vector<double> qvel(t.data->qvel, t.data->qvel + t.model->nv);
  // The same grasp on a drawer that was already open (no travel while grasped): not success.
  SetState(task, 0, qpos, qvel);
  t.gripper_cmd = 0;
  t.grasped_travel_m = 0;
  t.UpdateSuccess();
  EXPECT_FALSE(task.Success());
  // Fingers on the handle but the gripper commanded open: not a grasp.
  SetState(task, 0, qpos, qvel);
  t.gripper_cmd = 1;
  t.grasped_travel_m = 0.12;
  t.UpdateSuccess();
  EXPECT_FALSE(task.Success());
  // Grasped, with 0.12 m of the opening pulled: success.
  t.gripper_cmd = 0;
  t.UpdateSuccess();
  EXPECT_TRUE(task.Success());
}

TEST(BuiltinSuccess, AButtonCountsOnlyWhenAFingertipHoldsItDownFor200Ms) {
  Task task(TaskOptions{"push_button", 0});
  Task::Impl& t = TaskAccess::Get(task);
  // The cap down with nothing on it (as after a link knocked it): never success.
  task.Reset(0, InitMode::kFixed);
  t.data->qpos[t.object_qpos] = -0.012;
  mj_forward(t.model, t.data);
  for (int k = 0; k < 2 * kDwellSubsteps; ++k) t.UpdateSuccess();
  EXPECT_FALSE(task.Success());
  EXPECT_GE(t.max_down_substeps, 2 * kDwellSubsteps);  // the old rule's measure passed at once
  ASSERT_TRUE(ReplayExpertUntilSuccess(task, 0));
  const std::vector<double> qpos(t.data->qpos, t.data->qpos + t.model->nq);
  const std::vector<double> qvel(t.data->qvel, t.data->qvel + t.model->nv);
  // The expert's fingertips on the pressed cap: success after the dwell, not before.
  SetState(task, 0, qpos, qvel);
  for (int k = 0; k < kDwellSubsteps - 1; ++k) t.UpdateSuccess();
  EXPECT_FALSE(task.Success());
  t.UpdateSuccess();
  EXPECT_TRUE(task.Success());
  // The cap raised to 6 mm down, off the fingertips: not success.
  SetState(task, 0, qpos, qvel);
  t.data->qpos[t.object_qpos] = -0.006;
  mj_forward(t.model, t.data);
  for (int k = 0; k < 2 * kDwellSubsteps; ++k) t.UpdateSuccess();
  EXPECT_FALSE(task.Success());
}

// Prints the random baseline under the new and the old rules and the expert's success (set
// D3P_MEASURE_N for the number of episodes, 40 by default).
TEST(BuiltinSuccess, DISABLED_MeasureBuiltinRules) {
  const char* env = std::getenv("D3P_MEASURE_N");
  const int n = env ? std::atoi(env) : 40;
  for (const std::string& name : BuiltinTaskNames()) {
    Task task(TaskOptions{name, 0});
    const Task::Impl& t = TaskAccess::Get(task);
    RandomController random(task.spec(), 1000);
    int ok = 0, old_rule = 0, expert = 0;
    for (int i = 0; i < n; ++i) {
      ok += Rollout(task, random, 1000 + i);
      old_rule += name == "open_drawer" ? t.max_open_m >= 0.15 : t.max_down_substeps > 0;
    }
    for (int i = 0; i < n; ++i) expert += RunExpert(task, i, InitMode::kFixed).success;
    std::printf("[ measure  ] %s: random %d/%d (old rule %d/%d), expert %d/%d\n", name.c_str(), ok,
                n, old_rule, n, expert, n);
  }
}

}  // namespace
}  // namespace d3p::sim

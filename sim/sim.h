// d3p::sim: built-in MuJoCo tasks, scripted experts and offscreen cameras.
//
// A Panda-like arm (7 revolute joints + a parallel gripper, position servos, MJCF written for
// d3p under sim/models/, compiled into the library) on a table, with tasks from the D3P
// paper: open_drawer and push_button. A Task is reset from a seed (object placement, and with
// InitMode::kRandom every arm joint perturbed by up to +-10 degrees), stepped with absolute
// joint targets + a gripper command (the paper's action space), observed as two 128x128 RGB
// cameras (front, wrist) rendered offscreen with OSMesa + the 8-d proprio vector, and asked
// whether it succeeded. Scripted experts (damped least-squares IK through MuJoCo's Jacobians,
// waypoints, a retry when the grasp slips) produce demonstrations, written straight into the
// d3p dataset format or as RLBench-style episode folders.
//
// Timing: physics dt = 2 ms; one control step = 50 physics substeps = 0.1 s, so the control
// rate (and the dataset's fps) is 10 Hz, the paper's rate.
//
// Peer benchmarks beside them (TaskSpec, docs/sim.md): five Meta-World v3 tasks (80 Hz
// end-effector deltas) and ALOHA sim's two (50 Hz, 14-d joint targets), on their vendored scenes.
//
// This header is the module's umbrella: it includes every public header of sim/, one per
// concern, and a file may include just the one it needs:
//   sim/task.h   the constants, TaskNames, TaskSpec / DescribeTask, InitMode, TaskOptions,
//                Observation, Task
//   sim/demos.h  ExpertOptions, RunExpert, ActionConvention, WriteDemos, WriteRlbenchDemos
//   sim/eval.h   Controller, HoldController, RandomController, Evaluate
//   sim/bench.h  BenchSim (`d3p bench sim`), BackendDescription
//
// Input: seeds, options. Output: Observation / Episode (plain arrays), files on disk.
// Depends on: dataset (public header), MuJoCo 2.2, OSMesa, zlib (all private to the .cc files).
#pragma once

#include "dataset/dataset.h"
#include "sim/bench.h"
#include "sim/demos.h"
#include "sim/eval.h"
#include "sim/task.h"

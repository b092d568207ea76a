// STUDY.yaml -> study::Spec, strictly: every key known and given once, every value checked,
// every system's train config built and validated before anything runs; the cell grid, the
// folder layout and the training-run key.

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "base/base.h"
#include "base/yaml.h"
#include "study/internal.h"
#include "study/study.h"

namespace d3p::study {
namespace {

struct Ctx {
  std::string origin;
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw std::invalid_argument(origin + ": " + key + ": " + what);
  }
};

std::string Text(const YAML::Node& n) { return base::YamlText(n); }

void RequireMap(const Ctx& x, const YAML::Node& n, const std::string& key,
                const std::set<std::string>& known) {
  if (!n.IsMap()) x.Fail(key, "expected a map, got '" + Text(n) + "'");
  if (const std::optional<std::string> k = base::FindUnknownKey(n, known)) {
    std::string list;
    for (const auto& s : known) list += (list.empty() ? "" : ", ") + s;
    x.Fail(key.empty() ? *k : key + "." + *k, "unknown key (known: " + list + ")");
  }
}

template <typename T>
T Get(const Ctx& x, const YAML::Node& n, const std::string& key, const char* want) {
  if (std::optional<T> v = base::YamlScalar<T>(n)) return *v;
  x.Fail(key, std::string("expected ") + want + ", got '" + Text(n) + "'");
}

int GetInt(const Ctx& x, const YAML::Node& n, const std::string& key, int lo, int hi) {
  const long long v = Get<long long>(x, n, key, "an integer");
  if (v < lo || v > hi)
    x.Fail(key, "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                    std::to_string(v));
  return int(v);
}

uint64_t GetSeed(const Ctx& x, const YAML::Node& n, const std::string& key) {
  const long long v = Get<long long>(x, n, key, "a seed (integer >= 0)");
  if (v < 0) x.Fail(key, "a seed must be >= 0, got " + std::to_string(v));
  return uint64_t(v);
}

bool IdSafe(const std::string& s, const std::string& extra) {
  if (s.empty()) return false;
  for (char ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_' &&
        extra.find(ch) == std::string::npos)
      return false;
  return true;
}

template <typename F>
void ForList(const Ctx& x, const YAML::Node& n, const std::string& key, F f) {
  if (!n.IsSequence() || n.size() == 0)
    x.Fail(key, "expected a non-empty list, got '" + Text(n) + "'");
  for (size_t i = 0; i < n.size(); ++i) f(n[i], key + "[" + std::to_string(i) + "]");
}

std::vector<SetKey> ParseSets(const Ctx& x, const YAML::Node& n, const std::string& key) {
  if (!n.IsMap()) x.Fail(key, "expected a map of train config keys, got '" + Text(n) + "'");
  std::vector<SetKey> out;
  for (const auto& kv : n) out.push_back({kv.first.as<std::string>(), Text(kv.second)});
  return out;
}

void ApplySets(const std::vector<SetKey>& sets, const std::string& origin, train::TrainConfig* c) {
  for (const auto& [k, v] : sets) train::ApplyYaml(k + ": " + v, origin, c);
}

// `value` checked by an enum's Parse...() (the names exist once, in the enum's table);
// a bad one fails with the table's "'X' is not one of a|b|c".
template <typename Parse>
void CheckName(const Ctx& x, const std::string& key, const std::string& value, Parse parse) {
  try {
    parse(value);
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    const size_t colon = m.find(": ");
    x.Fail(key, colon == std::string::npos ? m : m.substr(colon + 2));
  }
}

// name, image_size, demo_seed, tasks, train_seeds, demo_noise, demos, train.
void ParseGrid(const Ctx& x, const YAML::Node& root, Spec* out) {
  Spec& s = *out;
  s.name = Get<std::string>(x, root["name"], "name", "a name");
  if (!IdSafe(s.name, ".-"))
    x.Fail("name", "use letters, digits, '_', '.', '-', got '" + s.name + "'");
  if (root["image_size"]) {
    s.image_size = GetInt(x, root["image_size"], "image_size", 32, 128);
    if (s.image_size % 32)
      x.Fail("image_size",
             "must be 32, 64, 96 or 128 (sim cameras <= 128, model: multiple of "
             "32), got " +
                 std::to_string(s.image_size));
  }
  if (root["demo_seed"]) s.demo_seed = GetSeed(x, root["demo_seed"], "demo_seed");
  const auto tasks = sim::TaskNames();
  ForList(x, root["tasks"], "tasks", [&](const YAML::Node& n, const std::string& k) {
    const auto t = Get<std::string>(x, n, k, "a task name");
    if (std::find(tasks.begin(), tasks.end(), t) == tasks.end())
      x.Fail(k, "unknown task '" + t + "' (open_drawer | push_button)");
    if (std::count(s.tasks.begin(), s.tasks.end(), t)) x.Fail(k, "task '" + t + "' given twice");
    s.tasks.push_back(t);
  });
  ForList(x, root["train_seeds"], "train_seeds", [&](const YAML::Node& n, const std::string& k) {
    const uint64_t v = GetSeed(x, n, k);
    if (std::count(s.train_seeds.begin(), s.train_seeds.end(), v)) x.Fail(k, "seed given twice");
    s.train_seeds.push_back(v);
  });
  if (const YAML::Node dn = root["demo_noise"]) {
    // One value for every task, or a map task -> metres.
    auto metres = [&](const YAML::Node& n, const std::string& key) {
      const double v = Get<double>(x, n, key, "metres (0..0.05)");
      if (!(v >= 0 && v <= 0.05)) x.Fail(key, "must be in 0..0.05 m, got " + Text(n));
      return v;
    };
    if (dn.IsMap()) {
      for (const auto& kv : dn) {
        const auto t = kv.first.as<std::string>();
        if (std::find(s.tasks.begin(), s.tasks.end(), t) == s.tasks.end())
          x.Fail("demo_noise." + t, "not one of the study's tasks");
        s.demo_noise[t] = metres(kv.second, "demo_noise." + t);
      }
    } else {
      const double v = metres(dn, "demo_noise");
      for (const auto& t : s.tasks) s.demo_noise[t] = v;
    }
  }
  ForList(x, root["demos"], "demos", [&](const YAML::Node& n, const std::string& k) {
    const int v = GetInt(x, n, k, 1, 100000);
    if (std::count(s.demos.begin(), s.demos.end(), v)) x.Fail(k, "count given twice");
    s.demos.push_back(v);
  });
  if (root["train"]) s.train = ParseSets(x, root["train"], "train");
}

// The study's `eval` map.
void ParseEval(const Ctx& x, const YAML::Node& e, Spec* s) {
  RequireMap(x, e, "eval", {"episodes", "seed", "init", "sampling_steps", "device"});
  if (e["episodes"]) s->episodes = GetInt(x, e["episodes"], "eval.episodes", 1, 1000000);
  if (e["seed"]) s->eval_seed = GetSeed(x, e["seed"], "eval.seed");
  if (e["sampling_steps"])
    s->sampling_steps = GetInt(x, e["sampling_steps"], "eval.sampling_steps", 0, 10000);
  if (e["device"]) {
    s->device = Get<std::string>(x, e["device"], "eval.device", "cpu or cuda");
    CheckName(x, "eval.device", s->device, model::ParseDevice);
  }
  if (e["init"]) {
    s->inits.clear();
    ForList(x, e["init"], "eval.init", [&](const YAML::Node& n, const std::string& k) {
      const auto name = Get<std::string>(x, n, k, "fixed or random");
      sim::InitMode m{};
      try {
        m = sim::ParseInitMode(name);
      } catch (const std::invalid_argument&) {
        x.Fail(k, "must be fixed or random, got '" + name + "'");
      }
      if (std::count(s->inits.begin(), s->inits.end(), m)) x.Fail(k, "given twice");
      s->inits.push_back(m);
    });
  }
}

// A system's `eval` map (key `ek`).
void ParseSystemEval(const Ctx& x, const YAML::Node& e, const std::string& ek, System* sys) {
  RequireMap(x, e, ek, {"horizon", "aggregation", "branches", "sampling_steps"});
  if (e["horizon"]) sys->eval_horizon = GetInt(x, e["horizon"], ek + ".horizon", 1, 1024);
  if (e["sampling_steps"])
    sys->sampling_steps = GetInt(x, e["sampling_steps"], ek + ".sampling_steps", 0, 10000);
  if (e["aggregation"]) {
    sys->aggregation = Get<std::string>(x, e["aggregation"], ek + ".aggregation", "a name");
    CheckName(x, ek + ".aggregation", sys->aggregation, export_::ParseAggregation);
  }
  if (e["branches"]) {
    sys->branches = Get<std::string>(x, e["branches"], ek + ".branches", "a name");
    CheckName(x, ek + ".branches", sys->branches, export_::ParseBranchChoice);
  }
}

// Builds and checks a system's train config now, so that a bad key fails before any cell.
// `teacher`: the index of its teacher system, -1 when it is not distilled.
void CheckSystemConfig(const Ctx& x, const Spec& s, const System& sys, int teacher,
                       const std::string& k) {
  const std::string& origin = x.origin;
  try {
    train::TrainConfig c;
    if (teacher >= 0) {
      c = train::LoadPreset(s.systems[teacher].preset);
      ApplySets(s.train, origin + ": train", &c);
      ApplySets(s.systems[teacher].set, origin + ": " + k + " teacher set", &c);
      train::ApplyYaml("preset: " + sys.preset, origin + ": " + k + ".preset", &c);
      c.teacher = "(the teacher's run)";
      if (c.student_down_dims.empty())
        x.Fail(k + ".preset",
               "a distilled system needs a student preset (cm, tiny_cm), got '" + sys.preset + "'");
    } else {
      c = train::LoadPreset(sys.preset);
      ApplySets(s.train, origin + ": train", &c);
    }
    ApplySets(sys.set, origin + ": " + k + ".set", &c);
    c.image_size = s.image_size;
    train::ValidateConfig(c);
  } catch (const std::invalid_argument& err) {
    const std::string m = err.what();
    if (m.rfind(origin, 0) == 0) throw;
    x.Fail(k + " (" + sys.name + ")", m);
  }
}

// The teacher of a distilled system `sys` (key k): its index among the earlier systems, and
// sys.horizon set to the teacher's.
int ResolveTeacher(const Ctx& x, const Spec& s, const YAML::Node& n, const std::string& k,
                   System* sys) {
  sys->distill = Get<std::string>(x, n["distill"], k + ".distill", "a system name");
  int teacher = -1;
  for (size_t i = 0; i < s.systems.size(); ++i)
    if (s.systems[i].name == sys->distill) teacher = int(i);
  if (teacher < 0)
    x.Fail(k + ".distill", "no earlier system named '" + sys->distill + "' (the teacher)");
  if (!s.systems[teacher].distill.empty())
    x.Fail(k + ".distill", "'" + sys->distill + "' is distilled itself; name a trained system");
  if (n["horizon"] && sys->horizon != s.systems[teacher].horizon)
    x.Fail(k + ".horizon", "a distilled system trains on its teacher's demos (horizon " +
                               std::to_string(s.systems[teacher].horizon) + ")");
  sys->horizon = s.systems[teacher].horizon;
  return teacher;
}

// One entry of `systems` (key k), checked against the systems before it.
System ParseSystem(const Ctx& x, const Spec& s, const YAML::Node& n, const std::string& k,
                   const std::vector<std::string>& presets) {
  RequireMap(x, n, k, {"name", "label", "preset", "set", "horizon", "eval", "distill"});
  System sys;
  if (!n["name"]) x.Fail(k + ".name", "missing (required)");
  if (!n["preset"]) x.Fail(k + ".preset", "missing (required)");
  sys.name = Get<std::string>(x, n["name"], k + ".name", "a name");
  if (!IdSafe(sys.name, ""))
    x.Fail(k + ".name", "use letters, digits and '_' (it names folders), got '" + sys.name +
                            "'; put display text in 'label'");
  for (const auto& o : s.systems)
    if (o.name == sys.name) x.Fail(k + ".name", "system '" + sys.name + "' given twice");
  sys.label = n["label"] ? Get<std::string>(x, n["label"], k + ".label", "text") : sys.name;
  sys.preset = Get<std::string>(x, n["preset"], k + ".preset", "a preset name");
  if (std::find(presets.begin(), presets.end(), sys.preset) == presets.end()) {
    std::string list;
    for (const auto& p : presets) list += (list.empty() ? "" : " ") + p;
    x.Fail(k + ".preset", "unknown preset '" + sys.preset + "' (presets: " + list + ")");
  }
  if (n["set"]) sys.set = ParseSets(x, n["set"], k + ".set");
  if (n["horizon"]) sys.horizon = GetInt(x, n["horizon"], k + ".horizon", 1, 1024);
  const int teacher = n["distill"] ? ResolveTeacher(x, s, n, k, &sys) : -1;
  if (const YAML::Node e = n["eval"]) ParseSystemEval(x, e, k + ".eval", &sys);
  CheckSystemConfig(x, s, sys, teacher, k);
  return sys;
}

}  // namespace

Spec ParseSpec(const std::string& text, const std::string& origin) {
  const Ctx x{origin};
  const YAML::Node root = base::LoadYaml(text, origin);
  if (!root.IsMap()) throw std::invalid_argument(origin + ": expected a map of study keys");
  // A key given twice: yaml-cpp keeps both, `node[key]` sees only the first while iterating
  // sees both (`steps: 2` then `steps: 100000000` would train the second).
  if (const std::optional<base::YamlKey> twice = base::FindDuplicateKey(root))
    x.Fail(twice->path, "given twice (each key may appear once)");
  RequireMap(x, root, "",
             {"name", "systems", "tasks", "train_seeds", "demos", "demo_seed", "demo_noise",
              "image_size", "train", "eval"});
  for (const char* k : {"name", "systems", "tasks", "train_seeds", "demos"})
    if (!root[k]) x.Fail(k, "missing (required)");
  Spec s;
  s.path = origin;
  ParseGrid(x, root, &s);
  if (const YAML::Node e = root["eval"]) ParseEval(x, e, &s);
  const auto presets = train::PresetNames();
  ForList(x, root["systems"], "systems", [&](const YAML::Node& n, const std::string& k) {
    s.systems.push_back(ParseSystem(x, s, n, k, presets));
  });
  return s;
}

Spec LoadSpec(const std::string& path) {
  std::string text;
  try {
    text = base::ReadFile(path);
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    if (m == path + ": cannot read")
      throw std::runtime_error(path + ": cannot read the study file");
    throw;
  }
  return ParseSpec(text, path);
}

std::vector<Cell> Cells(const Spec& s) {
  std::vector<Cell> out;
  for (size_t i = 0; i < s.systems.size(); ++i)
    for (const auto& t : s.tasks)
      for (int d : s.demos)
        for (uint64_t seed : s.train_seeds) {
          Cell c;
          c.index = int(out.size());
          c.system = int(i);
          c.task = t;
          c.demos = d;
          c.train_seed = seed;
          c.id =
              s.systems[i].name + "-" + t + "-n" + std::to_string(d) + "-s" + std::to_string(seed);
          out.push_back(c);
        }
  return out;
}

Cell TeacherCell(const Spec& s, const Cell& cell) {
  const System& sys = s.systems.at(cell.system);
  for (const Cell& c : Cells(s))
    if (s.systems[c.system].name == sys.distill && c.task == cell.task && c.demos == cell.demos &&
        c.train_seed == cell.train_seed)
      return c;
  throw std::invalid_argument(s.path + ": system " + sys.name + " has no teacher cell");
}

train::TrainConfig CellConfig(const Spec& s, const Cell& cell, const std::string& data,
                              const std::string& out, const std::string& teacher_run) {
  const System& sys = s.systems.at(cell.system);
  train::TrainConfig c;
  if (!sys.distill.empty()) {  // the teacher's config, then the student overlay
    c = CellConfig(s, TeacherCell(s, cell), data, "");
    train::ApplyYaml("preset: " + sys.preset, s.path + ": system " + sys.name, &c);
    c.teacher = teacher_run;
  } else {
    c = train::LoadPreset(sys.preset);
    ApplySets(s.train, s.path + ": train", &c);
  }
  ApplySets(sys.set, s.path + ": system " + sys.name + " set", &c);
  // No cameras named: the task's, which its demos hold in this order (training would resolve the
  // same from the dataset; named here, they are in the run's config text and so in its hash).
  if (c.cameras.empty()) c.cameras = sim::DescribeTask(cell.task).cameras;
  c.image_size = s.image_size;
  c.data = data;
  c.out = out;
  c.seed = cell.train_seed;
  return c;
}

std::string CellDir(const std::string& dir, const Cell& cell) { return dir + "/cells/" + cell.id; }
std::string CellJson(const std::string& dir, const Cell& cell) {
  return CellDir(dir, cell) + "/cell.json";
}

std::string DemoPath(const std::string& dir, const Spec& s, const Cell& cell) {
  const int h = s.systems.at(cell.system).horizon;
  const auto noise = s.demo_noise.find(cell.task);
  std::string tag;
  if (noise != s.demo_noise.end() && noise->second > 0) {
    char mm[32];
    std::snprintf(mm, sizeof mm, "_noise%gmm", noise->second * 1000);
    tag = mm;
  }
  return dir + "/demos/" + cell.task + "_n" + std::to_string(cell.demos) + "_s" +
         std::to_string(s.demo_seed) + (h == 4 ? "" : "_h" + std::to_string(h)) + tag + ".h5";
}

std::string TrainDir(const std::string& dir, const Spec& s, const Cell& cell) {
  const std::string teacher = s.systems.at(cell.system).distill.empty()
                                  ? ""
                                  : TrainDir(dir, s, TeacherCell(s, cell)) + "/run";
  const train::TrainConfig want = CellConfig(s, cell, DemoPath(dir, s, cell), "", teacher);
  const std::string text = train::ConfigToYaml(want) + "\n";
  const uint64_t h = base::Fnv1a64(text.data(), text.size(), base::kFnv1aLegacyBasis);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  const std::string prefix =
      cell.task + "_n" + std::to_string(cell.demos) + "_s" + std::to_string(cell.train_seed) + "_";
  const std::string path = dir + "/runs/" + prefix + hex;
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(path, ec)) return path;
  // A run an older d3p started: its config text lacks the keys added since (so its hash
  // differs), but read into today's config (those keys at their defaults, which keep the older
  // behaviour) it is the same training. Reuse it rather than train again from step 0.
  for (const auto& e : fs::directory_iterator(dir + "/runs", ec)) {
    const std::string name = e.path().filename().string();
    const fs::path yaml = e.path() / "run" / "config.yaml";
    if (name.rfind(prefix, 0) != 0 || !fs::exists(yaml, ec)) continue;
    train::TrainConfig old;
    try {
      train::ApplyYaml(base::ReadFile(yaml.string()), yaml.string(), &old);
    } catch (const std::exception&) {
      continue;  // a key today's d3p does not know: another training
    }
    old.out = want.out;          // the run folder itself
    old.threads = want.threads;  // --threads of the invocation, not the training
    if (train::ConfigToYaml(old) == train::ConfigToYaml(want)) return e.path().string();
  }
  return path;
}

bool CellRunning(const std::string& dir, const Cell& cell) {
  const std::string lock = CellDir(dir, cell) + "/lock";
  // O_NONBLOCK: a FIFO named `lock` must not block the report.
  const int fd = ::open(lock.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return false;
  const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  ::close(fd);
  return held;
}

}  // namespace d3p::study

// base/yaml.h: the strict-YAML checks shared by train configs, ingest map files and study files.
#include "base/yaml.h"

#include <gtest/gtest.h>

#include <string>

namespace d3p::base {
namespace {

TEST(Yaml, SyntaxErrorNamesOriginAndLine) {
  try {
    LoadYaml("a: 1\nb: [1, 2\n", "f.yaml");
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("f.yaml: not valid YAML: ", 0), 0u) << m;
    EXPECT_NE(m.find("(line "), std::string::npos) << m;
  }
}

TEST(Yaml, DuplicateKeysAtAnyDepthAreFound) {
  EXPECT_FALSE(FindDuplicateKey(LoadYaml("a: 1\nb: {c: 1, d: 2}\ne: [{f: 1}, {f: 2}]\n", "x")));
  auto top = FindDuplicateKey(LoadYaml("steps: 2\nlr: 1\nsteps: 100000000\n", "x"));
  ASSERT_TRUE(top);
  EXPECT_EQ(top->path, "steps");
  EXPECT_EQ(top->line, 3);
  auto nested = FindDuplicateKey(LoadYaml("train:\n  steps: 2\n  steps: 3\n", "x"));
  ASSERT_TRUE(nested);
  EXPECT_EQ(nested->path, "train.steps");
  auto in_list =
      FindDuplicateKey(LoadYaml("systems:\n  - {name: a}\n  - {set: {b: 1, b: 2}}\n", "x"));
  ASSERT_TRUE(in_list);
  EXPECT_EQ(in_list->path, "systems[1].set.b");
}

TEST(Yaml, UnknownKeyIsTheFirstNotKnown) {
  const YAML::Node m = LoadYaml("rate: 10\ncolour: red\nshape: round\n", "x");
  EXPECT_EQ(FindUnknownKey(m, {"rate", "shape"}).value_or(""), "colour");
  EXPECT_FALSE(FindUnknownKey(m, {"rate", "colour", "shape"}));
  EXPECT_FALSE(FindUnknownKey(LoadYaml("[1, 2]", "x"), {}));  // not a mapping
}

TEST(Yaml, ScalarsConvertOrSayNo) {
  const YAML::Node m = LoadYaml("n: 12\nf: 0.5\nword: near\nlist: [1, 2]\n", "x");
  EXPECT_EQ(YamlScalar<int>(m["n"]).value_or(-1), 12);
  EXPECT_DOUBLE_EQ(YamlScalar<double>(m["f"]).value_or(-1), 0.5);
  EXPECT_FALSE(YamlScalar<int>(m["word"]));
  EXPECT_FALSE(YamlScalar<int>(m["list"]));
  EXPECT_EQ(YamlText(m["list"]), "[1, 2]");
  EXPECT_EQ(YamlText(m["word"]), "near");
}

}  // namespace
}  // namespace d3p::base

#include "funphase/train/run_folder.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "support/test_paths.h"

namespace funphase::train {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

void write_json(const fs::path& path, const json& j) { write_text_atomically(path, j.dump(2)); }

TEST(RunFolder, WritesTheHeaderAndReadsItBack) {
  const auto dir = funphase::testing::temp_dir("run_folder_header");
  RunConfigFile file;
  file.kind = RunKind::Autoencoder;
  file.parent = {"/runs/base", "0123456789abcdef"};  // fine-tuned: not checked
  file.body = json{{"model", {{"channels", 3}}}, {"classes", json::array({"walk"})}};
  RunFolder(dir).write_config(file);

  const std::string text = read_file(dir / "config.json");
  EXPECT_EQ(text.rfind("{\n  \"kind\": \"autoencoder\",\n  \"format_version\": 1,\n  \"parent\"", 0), 0u) << text;
  const json on_disk = json::parse(text);
  EXPECT_EQ(on_disk.at("kind"), "autoencoder");
  EXPECT_EQ(on_disk.at("format_version"), kRunFormatVersion);
  EXPECT_EQ(on_disk.at("parent"), (json{{"run", "/runs/base"}, {"fingerprint", "0123456789abcdef"}, {"use", "initial-weights"}}));
  EXPECT_EQ(on_disk.at("classes"), json::array({"walk"}));

  const RunConfigFile back = RunFolder(dir).read_config(RunKind::Autoencoder);
  EXPECT_EQ(back.kind, RunKind::Autoencoder);
  EXPECT_EQ(back.format_version, 1);
  EXPECT_EQ(back.parent.run, "/runs/base");
  EXPECT_EQ(back.parent.fingerprint, "0123456789abcdef");
  EXPECT_EQ(parent_use_of(back.kind), ParentUse::InitialWeights);
  EXPECT_EQ(back.body, file.body);  // the header keys are not part of the body
  EXPECT_EQ(RunFolder(dir).kind(), RunKind::Autoencoder);

  RunConfigFile no_parent;
  no_parent.kind = RunKind::Autoencoder;
  no_parent.body = json{{"model", json::object()}, {"train", json::object()}};
  RunFolder(dir).write_config(no_parent);
  EXPECT_FALSE(json::parse(read_file(dir / "config.json")).contains("parent"));
  EXPECT_TRUE(RunFolder(dir).read_config(RunKind::Autoencoder).parent.empty());
}

// Each trainer's config.json as it was written before the header (format 0).
TEST(RunFolder, ReadsTheFoldersWrittenBeforeTheHeader) {
  const auto dir = funphase::testing::temp_dir("run_folder_legacy");
  const RunFolder run(dir);
  struct Legacy {
    json config;
    RunKind kind;
    ParentRun parent;
    json body;
  };
  const std::vector<Legacy> cases = {
      {{{"model", {{"channels", 8}}}, {"train", json::object()}, {"data", json::object()}},
       RunKind::Autoencoder, {}, {{"model", {{"channels", 8}}}, {"train", json::object()}, {"data", json::object()}}},
      {{{"model", 1}, {"train", 2}, {"init", {{"run", "/runs/base"}, {"fingerprint", "aa"}}}},
       RunKind::Autoencoder, {"/runs/base", "aa"}, {{"model", 1}, {"train", 2}}},
      {{{"model_kind", "deepphase"}, {"model", 1}, {"train", 2}}, RunKind::DeepPhase, {}, {{"model", 1}, {"train", 2}}},
      {{{"format", "funphase-diffusion-run"}, {"ae_run", "/runs/ae"}, {"ae_fingerprint", ""}, {"classes", 3}},
       RunKind::Diffusion, {"/runs/ae", ""}, {{"classes", 3}}},
      {{{"format", "funphase-controller-run"}, {"ae_run", ""}, {"ae_fingerprint", ""}, {"fps", 30}},
       RunKind::Controller, {}, {{"fps", 30}}},
  };
  for (const auto& c : cases) {
    write_json(run.config_path(), c.config);
    EXPECT_EQ(run.kind(), c.kind) << c.config.dump();
    const RunConfigFile file = run.read_config(c.kind);
    EXPECT_EQ(file.format_version, 0) << c.config.dump();
    EXPECT_EQ(file.parent.run, c.parent.run) << c.config.dump();
    EXPECT_EQ(file.parent.fingerprint, c.parent.fingerprint) << c.config.dump();
    EXPECT_EQ(file.body, c.body) << c.config.dump();
  }
}

TEST(RunFolder, RefusesAnotherKindAndHeadersItCannotRead) {
  const auto dir = funphase::testing::temp_dir("run_folder_refusals");
  const RunFolder run(dir);
  const std::string config = run.config_path().string();
  auto message = [&](const json& j, RunKind expected) {
    write_json(run.config_path(), j);
    return funphase::testing::error_message([&] { run.read_config(expected); });
  };
  EXPECT_EQ(message({{"kind", "deepphase"}, {"format_version", 1}}, RunKind::Autoencoder),
            config + ": a DeepPhase run, not an autoencoder run (train one with funphase train)");
  EXPECT_EQ(message({{"model_kind", "deepphase"}, {"model", 1}}, RunKind::Controller),
            config + ": a DeepPhase run, not a controller run (train one with funphase train-controller)");
  EXPECT_EQ(message({{"kind", "autoencoder"}, {"format_version", 2}}, RunKind::Autoencoder),
            config + ": format_version 2: written by a newer funphase (this one reads up to 1)");
  EXPECT_EQ(message({{"kind", "vae"}, {"format_version", 1}}, RunKind::Autoencoder),
            config + ": kind: \"vae\" is no run kind this funphase knows");
  EXPECT_EQ(message({{"kind", "autoencoder"}}, RunKind::Autoencoder), config + ": format_version: missing key");
  EXPECT_EQ(message({{"kind", "diffusion"}, {"format_version", 1}, {"parent", {{"run", "/a"}, {"use", "copy"}}}},
                    RunKind::Diffusion),
            config + ": parent.use: \"copy\" (expected \"encoder\" or \"initial-weights\")");
  EXPECT_EQ(message({{"kind", "diffusion"}, {"format_version", 1}, {"parent", {{"run", "/a"}, {"use", "initial-weights"}}}},
                    RunKind::Diffusion),
            config + ": parent.use: \"initial-weights\", but a diffusion run's parent is its encoder (\"encoder\")");
  EXPECT_EQ(message({{"kind", "deepphase"}, {"format_version", 1}, {"parent", {{"run", "/a"}, {"use", "encoder"}}}},
                    RunKind::DeepPhase),
            config + ": parent: a DeepPhase run has none");
  EXPECT_EQ(message({{"format_version", 1}, {"model", 1}, {"train", 2}}, RunKind::Autoencoder),
            config + ": kind: missing key (the file has \"format_version\")");
  EXPECT_EQ(message({{"format", "funphase-diffusion-run"}, {"ae_run", 7}}, RunKind::Diffusion),
            config + ": ae_run: expected a string, got 7");
  EXPECT_EQ(message({{"model", 1}, {"train", 2}, {"init", "/runs/base"}}, RunKind::Autoencoder),
            config + ": init: expected an object, got \"/runs/base\"");
  EXPECT_EQ(message({{"steps", 3}}, RunKind::Autoencoder), config + ": no \"kind\": not the config of a funphase run");
  write_json(run.config_path(), {{"kind", "autoencoder"}, {"format_version", 2}});
  EXPECT_FALSE(run.kind().has_value());
  write_text_atomically(run.config_path(), "{\"kind\": ");
  EXPECT_FALSE(run.kind().has_value());  // never throws
  EXPECT_NE(funphase::testing::error_message([&] { run.read_config(RunKind::Autoencoder); }).find("malformed JSON"),
            std::string::npos);

  EXPECT_EQ(funphase::testing::error_message([&] { RunFolder(dir / "nope").read_config(RunKind::Diffusion); }),
            (dir / "nope").string() + ": not a run folder (no such folder)");
  const auto empty = funphase::testing::temp_dir("run_folder_empty");
  EXPECT_EQ(funphase::testing::error_message([&] { RunFolder(empty).read_config(RunKind::Diffusion); }),
            empty.string() + ": not a run folder (no config.json)");

  RunConfigFile bad;
  bad.body = json{{"kind", "diffusion"}};
  EXPECT_NE(funphase::testing::error_message([&] { run.write_config(bad); }).find("holds the header key \"kind\""),
            std::string::npos);
  RunConfigFile orphan_kind;
  orphan_kind.kind = RunKind::DeepPhase;
  orphan_kind.parent = {"/runs/ae", ""};
  EXPECT_EQ(funphase::testing::error_message([&] { run.write_config(orphan_kind); }),
            config + ": a DeepPhase run has no parent");
  // Every other kind writes the use it has.
  for (RunKind kind : {RunKind::Autoencoder, RunKind::Diffusion, RunKind::Controller}) {
    RunConfigFile child;
    child.kind = kind;
    child.parent = {"/runs/parent", ""};
    child.body = kind == RunKind::Autoencoder ? json{{"model", 1}, {"train", 2}} : json::object();
    run.write_config(child);
    const std::string use = kind == RunKind::Autoencoder ? "initial-weights" : "encoder";
    EXPECT_EQ(json::parse(read_file(run.config_path())).at("parent").at("use"), use) << run_kind_name(kind);
    EXPECT_EQ(parent_use_of(kind), kind == RunKind::Autoencoder ? ParentUse::InitialWeights : ParentUse::Encoder);
  }
  EXPECT_EQ(parent_use_of(RunKind::DeepPhase), std::nullopt);
}

TEST(RunFolder, AnEncoderParentIsCheckedOnEveryOpenAStartingPointIsNot) {
  const auto ae = funphase::testing::temp_dir("run_folder_parent");
  const auto child = funphase::testing::temp_dir("run_folder_child");
  write_text_atomically(ae / "checkpoint.pt", "weights, version 1");
  RunConfigFile file;
  file.kind = RunKind::Controller;
  file.parent = {ae.string(), run_fingerprint(ae)};
  RunFolder(child).write_config(file);
  EXPECT_NO_THROW(RunFolder(child).read_config(RunKind::Controller));

  write_text_atomically(ae / "checkpoint.pt", "weights, version 2");  // retrained under the child
  const std::string message = funphase::testing::error_message([&] { RunFolder(child).read_config(RunKind::Controller); });
  EXPECT_EQ(message.rfind((child / "config.json").string() + ": the autoencoder run " + ae.string() + " has changed", 0), 0u)
      << message;

  // A diffusion run written before the header, on the first weights: checked the same way.
  write_text_atomically(child / "config.json",
                        json{{"format", "funphase-diffusion-run"}, {"ae_run", ae.string()},
                             {"ae_fingerprint", file.parent.fingerprint}, {"classes", json::array()}}
                            .dump());
  EXPECT_NE(funphase::testing::error_message([&] { RunFolder(child).read_config(RunKind::Diffusion); }).find("has changed"),
            std::string::npos);

  file.kind = RunKind::Autoencoder;  // a fine-tuned run keeps a record of where it started, nothing more
  RunFolder(child).write_config(file);
  EXPECT_NO_THROW(RunFolder(child).read_config(RunKind::Autoencoder));

  fs::remove(ae / "checkpoint.pt");  // the encoder deleted: the message names the run that needs it
  file.kind = RunKind::Controller;
  RunFolder(child).write_config(file);
  EXPECT_EQ(funphase::testing::error_message([&] { RunFolder(child).read_config(RunKind::Controller); })
                .rfind((child / "config.json").string() + ": the run it was built on cannot be read (" + ae.string(), 0),
            0u);
}

TEST(RunFolder, ATrainingCommandNeitherOverwritesNorResumesTheWrongRun) {
  const auto dir = funphase::testing::temp_dir("run_folder_open");
  const RunFolder run(dir);
  EXPECT_NO_THROW(run.check_open(RunKind::Autoencoder, false));  // empty: a new run
  EXPECT_EQ(funphase::testing::error_message([&] { RunFolder(dir / "new").check_open(RunKind::Diffusion, true); }),
            (dir / "new").string() + ": not a run folder (no such folder), so nothing to --resume");

  RunConfigFile file;
  file.kind = RunKind::Diffusion;
  run.write_config(file);
  EXPECT_NO_THROW(run.check_open(RunKind::Diffusion, false));  // configured, never checkpointed: start again
  EXPECT_EQ(funphase::testing::error_message([&] { run.check_open(RunKind::Diffusion, true); }),
            dir.string() + ": no checkpoint.pt yet, so nothing to --resume (train it afresh)");

  write_text_atomically(run.checkpoint_path(), "weights");
  EXPECT_NO_THROW(run.check_open(RunKind::Diffusion, true));
  EXPECT_EQ(funphase::testing::error_message([&] { run.check_open(RunKind::Diffusion, false); }),
            dir.string() + ": already holds a trained diffusion run; pass --resume to continue it, or choose another --out");
  EXPECT_EQ(funphase::testing::error_message([&] { run.check_open(RunKind::Autoencoder, false); }),
            dir.string() + ": already holds a diffusion run; choose another --out");
  EXPECT_EQ(funphase::testing::error_message([&] { run.check_open(RunKind::Controller, true); }),
            dir.string() + ": a diffusion run, not a controller run; --resume continues a run of its own kind");

  // Written by a newer funphase: said so, resumed or not.
  write_json(run.config_path(), {{"kind", "diffusion"}, {"format_version", 9}});
  for (bool resume : {false, true}) {
    EXPECT_EQ(funphase::testing::error_message([&] { run.check_open(RunKind::Diffusion, resume); }),
              run.config_path().string() + ": format_version 9: written by a newer funphase (this one reads up to 1)");
  }
}

TEST(RunFolder, NamesEveryKind) {
  EXPECT_STREQ(run_kind_name(RunKind::Autoencoder), "autoencoder");
  EXPECT_STREQ(run_kind_name(RunKind::DeepPhase), "deepphase");
  EXPECT_STREQ(run_kind_name(RunKind::Diffusion), "diffusion");
  EXPECT_STREQ(run_kind_name(RunKind::Controller), "controller");
  EXPECT_EQ(run_kind_phrase(RunKind::Autoencoder), "an autoencoder run");
  EXPECT_EQ(run_kind_phrase(RunKind::DeepPhase), "a DeepPhase run");
}

}  // namespace
}  // namespace funphase::train

// Tests of the viz module: PCA known answers, raw features, the video
// camera and rasteriser, the ffmpeg/gnuplot outputs (format and size), the
// training-log reader, and the viewer's file collection and HTTP routes.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"
#include "funphase/viz/plots.h"
#include "funphase/viz/process.h"
#include "funphase/viz/stick_video.h"
#include "funphase/viz/viewer.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using namespace funphase;

namespace {

std::string bytes_of(const fs::path& p) { return read_file(p); }

uint32_t be32(const std::string& s, size_t at) {
  return (uint32_t(uint8_t(s[at])) << 24) | (uint32_t(uint8_t(s[at + 1])) << 16) | (uint32_t(uint8_t(s[at + 2])) << 8) |
         uint32_t(uint8_t(s[at + 3]));
}

// A 3-joint vertical stick (root at 0, 50 and 100 cm high), swaying in x.
viz::StickMotion sway(int64_t frames, double fps, double amplitude = 20) {
  viz::StickMotion m;
  m.label = "sway";
  m.fps = fps;
  m.parents = {-1, 0, 1};
  m.side = {0, -1, 1};
  m.positions = torch::zeros({frames, 3, 3});
  for (int64_t t = 0; t < frames; ++t) {
    const double x = amplitude * std::sin(2 * M_PI * t / std::max<int64_t>(1, frames - 1));
    for (int j = 0; j < 3; ++j) {
      m.positions[t][j][0] = x * j / 2.0;
      m.positions[t][j][1] = 50.0 * j;
    }
  }
  return m;
}

}  // namespace

TEST(Pca, EllipseKnownAnswer) {
  // An ellipse with semi-axes 3 and 1 in a rotated plane of R^3, evenly
  // sampled: PC1 along the long axis, explained shares exactly 0.9 / 0.1 / 0.
  const int64_t T = 360;
  auto theta = torch::arange(T, torch::kFloat64) * (2 * M_PI / T);
  auto local = torch::stack({3 * torch::cos(theta), torch::sin(theta), torch::zeros_like(theta)}, 1);  // [T, 3]
  const double c = std::cos(0.4), s = std::sin(0.4);
  auto R = torch::tensor({{c, -s, 0.0}, {s, c, 0.0}, {0.0, 0.0, 1.0}}, torch::kFloat64);
  auto x = local.matmul(R.t()) + torch::tensor({5.0, -2.0, 7.0}, torch::kFloat64);
  auto p = viz::pca(x, 3, false);
  EXPECT_NEAR(p.explained[0].item<double>(), 0.9, 1e-9);
  EXPECT_NEAR(p.explained[1].item<double>(), 0.1, 1e-9);
  EXPECT_NEAR(p.explained[2].item<double>(), 0.0, 1e-9);
  // Sample variance of 3 cos(theta): 9/2 * T / (T - 1).
  EXPECT_NEAR(p.variance[0].item<double>(), 4.5 * T / (T - 1), 1e-9);
  // PC1 = R's first column up to sign (sign fixed: largest entry positive).
  auto pc1 = p.components[0];
  EXPECT_NEAR(std::abs(pc1.dot(R.select(1, 0)).item<double>()), 1.0, 1e-9);
  EXPECT_GT(pc1.abs().max().item<double>(), 0);
  EXPECT_GT(pc1[pc1.abs().argmax()].item<double>(), 0);
  EXPECT_NEAR(p.mean[0].item<double>(), 5.0, 1e-9);
  // The projection is the centred data in PC coordinates: norms preserved.
  EXPECT_NEAR(p.projected.norm().item<double>(), (x - p.mean).norm().item<double>(), 1e-8);
}

TEST(Pca, StandardisingRemovesUnits) {
  torch::manual_seed(3);
  auto x = torch::randn({50, 4}, torch::kFloat64);
  auto scaled = x * torch::tensor({1.0, 100.0, 0.01, 7.0}, torch::kFloat64);
  auto a = viz::pca(x, 2, true), b = viz::pca(scaled, 2, true);
  EXPECT_TRUE(torch::allclose(a.projected, b.projected, 1e-8, 1e-8));
  EXPECT_NEAR(b.scale[1].item<double>() / a.scale[1].item<double>(), 100.0, 1e-9);
  // A constant column adds nothing and does not blow up.
  auto with_constant = torch::cat({x, torch::full({50, 1}, 3.0, torch::kFloat64)}, 1);
  auto c = viz::pca(with_constant, 2, true);
  EXPECT_TRUE(torch::allclose(c.explained.sum(), a.explained.sum() * 4.0 / 4.0, 1e-8, 1e-8));
  EXPECT_THROW(viz::pca(x.slice(0, 0, 1), 2, false), Error);
}

TEST(RawFeatures, RootThenSixD) {
  auto clip = data::synthesize_gait(data::default_gait_styles().front(), 2.0, 30.0, 1);
  auto f = viz::raw_motion_features(clip);
  ASSERT_EQ(f.dim(), 2);
  EXPECT_EQ(f.size(0), clip.num_frames());
  EXPECT_EQ(f.size(1), 3 + 6 * clip.num_joints());
  EXPECT_TRUE(torch::allclose(f.slice(1, 0, 3), clip.root_positions));
  // The identity rotation's 6D form is [1 0 0 0 1 0].
  data::Clip still = clip;
  still.rotations = torch::zeros_like(clip.rotations);
  still.rotations.select(2, 0).fill_(1);
  auto g = viz::raw_motion_features(still);
  auto expected = torch::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f}).repeat({clip.num_joints()});
  EXPECT_TRUE(torch::allclose(g[0].slice(0, 3), expected));
}

TEST(Camera, ThreeQuarterViewIsOrthonormal) {
  // Up is 15 degrees tilted: a vertical metre is cos(15°) m on screen.
  auto up = viz::project_three_quarter(0, 100, 0);
  EXPECT_NEAR(up.x, 0, 1e-12);
  EXPECT_NEAR(up.y, 100 * std::cos(15 * M_PI / 180), 1e-9);
  // +X seen from azimuth 35°: cos(35°) to the right.
  auto x = viz::project_three_quarter(100, 0, 0);
  EXPECT_NEAR(x.x, 100 * std::cos(35 * M_PI / 180), 1e-9);
  // Lengths are kept (an orthonormal change of basis).
  auto p = viz::project_three_quarter(3, -4, 12);
  EXPECT_NEAR(p.x * p.x + p.y * p.y + p.depth * p.depth, 169, 1e-9);
  // The camera sits on the +Z, +X, +Y side: nearer points have smaller depth.
  EXPECT_LT(viz::project_three_quarter(0, 0, 100).depth, 0);
}

TEST(StickVideo, FrameHasFigureOnWhite) {
  std::vector<viz::StickMotion> motions{sway(31, 30)};
  viz::VideoOptions o;
  o.panel_width = 160;
  o.height = 120;
  auto px = viz::render_stick_frame(motions, o, 0);
  ASSERT_EQ(px.size(), size_t(160 * 120 * 4));
  auto at = [&](int x, int y) { return px.data() + (y * 160 + x) * 4; };
  // Mostly white background (the floor grid and labels are the rest).
  int white = 0;
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 160; ++x) white += at(x, y)[0] == 255 && at(x, y)[1] == 255 && at(x, y)[2] == 255 ? 1 : 0;
  }
  EXPECT_GT(white, 160 * 120 * 6 / 10);
  // The stick is vertical at frame 0 and centred: the centre column holds dark pixels.
  int dark = 0;
  for (int y = 0; y < 120; ++y) {
    for (int x = 75; x <= 85; ++x) dark += at(x, y)[0] < 128 && at(x, y)[2] < 200 ? 1 : 0;
  }
  EXPECT_GT(dark, 30);
  // Frames differ as the stick sways.
  auto later = viz::render_stick_frame(motions, o, 8);
  EXPECT_NE(px, later);
}

TEST(StickVideo, FrameCountUsesTheLongestDuration) {
  viz::VideoOptions o;
  o.fps = 30;
  // 2 s at 30 fps and 1 s at 60 fps: 2 s of video = 61 frames.
  EXPECT_EQ(viz::video_frame_count({sway(61, 30), sway(61, 60)}, o), 61);
  o.fps = 10;
  EXPECT_EQ(viz::video_frame_count({sway(61, 30), sway(61, 60)}, o), 21);
}

TEST(StickVideo, GifAndMp4Files) {
  if (viz::find_program("ffmpeg").empty()) GTEST_SKIP() << "ffmpeg not installed";
  auto dir = funphase::testing::temp_dir("viz_video");
  viz::VideoOptions o;
  o.panel_width = 81;  // odd: MP4 rounds up to 82
  o.height = 64;
  o.fps = 15;
  std::vector<viz::StickMotion> motions{sway(16, 30), sway(31, 60)};
  viz::write_stick_video(motions, dir / "a.gif", o);
  auto gif = bytes_of(dir / "a.gif");
  ASSERT_GT(gif.size(), 13u);
  EXPECT_EQ(gif.substr(0, 6), "GIF89a");
  EXPECT_EQ(uint8_t(gif[6]) | (uint8_t(gif[7]) << 8), 162);
  EXPECT_EQ(uint8_t(gif[8]) | (uint8_t(gif[9]) << 8), 64);
  viz::write_stick_video(motions, dir / "a.mp4", o);
  auto mp4 = bytes_of(dir / "a.mp4");
  EXPECT_EQ(mp4.substr(4, 4), "ftyp");
  // No temporary files are left behind.
  int files = 0;
  for (auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 2);
  EXPECT_THROW(viz::write_stick_video(motions, dir / "a.avi", o), Error);
  fs::remove_all(dir);
}

TEST(Process, FailuresNameTheTool) {
  try {
    viz::run_program({"false"}, "job", "coreutils");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("job: false failed (exit 1)"), std::string::npos) << e.what();
  }
  try {
    viz::run_program({"funphase-no-such-tool"}, "job", "some-package");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not found on PATH (install Debian's some-package"), std::string::npos);
  }
  // Stdin reaches the child: `cmp` compares it with a file.
  auto dir = funphase::testing::temp_dir("viz_process");
  write_text_atomically(dir / "x.txt", "hello\n");
  EXPECT_NO_THROW(viz::run_program({"cmp", "-", (dir / "x.txt").string()}, "cmp", "diffutils",
                                   [](const std::function<bool(const void*, size_t)>& w) { w("hello\n", 6); }));
  EXPECT_THROW(viz::run_program({"cmp", "-", (dir / "x.txt").string()}, "cmp", "diffutils",
                                [](const std::function<bool(const void*, size_t)>& w) { w("hullo\n", 6); }),
               Error);
  fs::remove_all(dir);
}

TEST(Plots, TrainingLogReader) {
  auto dir = funphase::testing::temp_dir("viz_log");
  write_text_atomically(dir / "log.jsonl",
                        "{\"step\":10,\"loss\":2.0,\"lr\":1e-4}\n{\"step\":20,\"loss\":1.0,\"lr\":5e-5,\"val_loss\":1.5}\n");
  auto rows = viz::read_training_log(dir / "log.jsonl");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].step, 20);
  EXPECT_DOUBLE_EQ(rows[1].val_loss, 1.5);
  EXPECT_TRUE(std::isnan(rows[0].val_loss));
  write_text_atomically(dir / "bad.jsonl", "{\"step\":10,\"loss\":2.0}\n{\"step\":\n");
  try {
    viz::read_training_log(dir / "bad.jsonl");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 2);
  }
  write_text_atomically(dir / "empty.jsonl", "\n");
  EXPECT_THROW(viz::read_training_log(dir / "empty.jsonl"), InputError);
  fs::remove_all(dir);
}

TEST(Plots, PngFilesOfTheAskedSize) {
  if (viz::find_program("gnuplot").empty()) GTEST_SKIP() << "gnuplot not installed";
  auto dir = funphase::testing::temp_dir("viz_png");
  auto check_png = [](const fs::path& p, uint32_t w, uint32_t h) {
    auto b = bytes_of(p);
    ASSERT_GT(b.size(), 24u);
    EXPECT_EQ(b.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    EXPECT_EQ(b.substr(12, 4), "IHDR");
    EXPECT_EQ(be32(b, 16), w);
    EXPECT_EQ(be32(b, 20), h);
  };
  std::vector<viz::TrainingLogRow> rows;
  for (int s = 1; s <= 20; ++s) rows.push_back({s * 10, 1.0 / s, s % 5 == 0 ? 1.2 / s : NAN, 1e-4 * (1 - s / 25.0)});
  viz::plot_training_curves(rows, "it's a test", dir / "training.png", {640, 480});
  check_png(dir / "training.png", 640, 480);
  auto clip = data::synthesize_gait(data::default_gait_styles().front(), 2.0, 30.0, 1);
  auto raw = viz::raw_motion_features(clip);
  const int64_t T = raw.size(0);
  auto t = torch::arange(T, torch::kFloat32) / 30.0;
  auto manifold = torch::stack({torch::sin(6 * t), torch::cos(6 * t), 0.5 * torch::sin(12 * t), 0.5 * torch::cos(12 * t)}, 1);
  viz::plot_manifold_pca(manifold, raw, 30, "test", dir / "pca.png", {800, 600});
  check_png(dir / "pca.png", 800, 600);
  auto params = torch::rand({T, 3});
  viz::plot_phase_parameters(params - 0.5, params, params, params, 30, "test", dir / "phases.png", {700, 900});
  check_png(dir / "phases.png", 700, 900);
  int files = 0;
  for (auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 3);  // no temporary PNGs left
  EXPECT_THROW(viz::parse_size("640", "--size"), Error);
  EXPECT_EQ(viz::parse_size("640x480", "--size").height, 480);
  fs::remove_all(dir);
}

TEST(Viewer, CollectsFilesAndResults) {
  auto dir = funphase::testing::temp_dir("viz_collect");
  write_text_atomically(dir / "b.bvh", "x");
  write_text_atomically(dir / "a.bvh", "x");
  write_text_atomically(dir / "metrics.json", "{}");
  write_text_atomically(dir / "private.json", "{\"token\": 1}");  // not funphase's: never served
  auto files = viz::collect_viewer_files({dir.string()});
  ASSERT_EQ(files.bvh.size(), 2u);
  EXPECT_EQ(files.bvh[0].filename(), "a.bvh");
  ASSERT_EQ(files.results.size(), 1u);
  EXPECT_EQ(files.results[0].filename(), "metrics.json");
  write_text_atomically(dir / "results.json", std::string((1 << 20) + 1, ' '));  // over 1 MiB: skipped
  EXPECT_EQ(viz::collect_viewer_files({dir.string()}).results.size(), 1u);
  auto named = viz::collect_viewer_files({(dir / "a.bvh").string(), (dir / "private.json").string()});
  EXPECT_EQ(named.results.size(), 2u);  // named on the command line: shown
  auto single = viz::collect_viewer_files({(dir / "b.bvh").string(), (dir / "b.bvh").string()});
  EXPECT_EQ(single.bvh.size(), 1u);
  EXPECT_THROW(viz::collect_viewer_files({(dir / "missing.bvh").string()}), Error);
  EXPECT_THROW(viz::collect_viewer_files({(dir / "metrics.json").string()}), Error);  // no BVH
  EXPECT_THROW(viz::find_web_dir((dir / "nowhere").string()), Error);
  fs::remove_all(dir);
}

TEST(Viewer, ServesPageFilesAndResults) {
  auto dir = funphase::testing::temp_dir("viz_server");
  write_text_atomically(dir / "walk.bvh", "HIERARCHY\n");
  write_text_atomically(dir / "metrics.json", "{\"a\": 1}");
  viz::ViewerServer server(fs::path(FUNPHASE_SOURCE_DIR) / "web", viz::collect_viewer_files({(dir / "walk.bvh").string()}));
  const int port = server.bind(0);
  ASSERT_GT(port, 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(port) + "/");
  std::thread thread([&] { server.listen(); });
  httplib::Client client("127.0.0.1", port);
  std::string body;
  int status = 0;
  for (int tries = 0; tries < 100; ++tries) {
    if (auto r = client.Get("/api/files")) {
      status = r->status;
      body = r->body;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(status, 200);
  auto j = nlohmann::json::parse(body);
  ASSERT_EQ(j["bvh"].size(), 1u);
  EXPECT_EQ(j["bvh"][0]["name"], "walk.bvh");
  EXPECT_EQ(j["results"][0]["name"], "metrics.json");
  auto bvh = client.Get("/bvh/0");
  ASSERT_TRUE(bvh);
  EXPECT_EQ(bvh->body, "HIERARCHY\n");
  EXPECT_EQ(client.Get("/bvh/7")->status, 404);
  EXPECT_EQ(client.Get("/bvh/99999999999999999999999")->status, 404);  // a huge id: 404, not 500
  EXPECT_EQ(client.Get("/results/0")->body, "{\"a\": 1}");
  EXPECT_EQ(body.find(dir.string()), std::string::npos) << "no absolute paths in the API: " << body;
  EXPECT_EQ(client.Get("/../metrics.json")->status, 404);  // nothing outside the page's folder
  // DNS rebinding: a request for another host name is refused, and the
  // server still answers afterwards.
  auto rebound = client.Get("/api/files", httplib::Headers{{"Host", "evil.example:" + std::to_string(port)}});
  ASSERT_TRUE(rebound);
  EXPECT_EQ(rebound->status, 403);
  EXPECT_EQ(client.Get("/api/files")->status, 200);
  httplib::Client by_name("localhost", port);
  if (auto r = by_name.Get("/api/files")) {
    EXPECT_EQ(r->status, 200);
  }
  auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_NE(page->body.find("viewer.js"), std::string::npos);
  auto js = client.Get("/viewer.js");
  ASSERT_TRUE(js);
  EXPECT_NE(js->get_header_value("Content-Type").find("javascript"), std::string::npos);
  server.stop();
  thread.join();
  fs::remove_all(dir);
}

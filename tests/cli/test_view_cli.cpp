// `coweld view` as a user runs it, and its page in a real browser: headless Chromium loads the
// page written for the build's paper job, the page's status element (#coweld-status) must
// report no JavaScript error, the job's robot and sample counts, the exactness of its
// kinematics and a drawn frame; the screenshot must be of the window's size and not one colour.
// When Chromium cannot start here the tests are skipped, saying so.
#include "common/link/link_protocol.hpp"
#include "host/job/job_codec.hpp"
#include "support/paper_job.hpp"
#include "support/shell_run.hpp"
#include "support/temp_dir.hpp"

#include <coweld_lcm/telemetry_t.hpp>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <zlib.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <unordered_map>
#include <string>
#include <vector>

namespace coweld {
namespace {
namespace fs = std::filesystem;

test::ShellRun coweld(const std::string& args, bool with_stderr = true) {
  return test::sh(std::string(COWELD_BIN_DIR) + "/coweld " + args, with_stderr);
}

const char* kChromiumFlags =
    " --headless --no-sandbox --disable-gpu --use-angle=swiftshader --enable-unsafe-swiftshader --hide-scrollbars"
    " --no-first-run";

/// Runs headless Chromium with `args` on a profile of its own (tests may run in parallel; two
/// browsers on one profile would hand their pages to each other), at most `seconds` long.
test::ShellRun chromium(const std::string& args, int seconds = 300, bool with_stderr = false) {
  return test::sh("p=$(mktemp -d) && timeout " + std::to_string(seconds) + " chromium" + kChromiumFlags +
                      " --user-data-dir=\"$p\" " + args + "; rc=$?; rm -rf \"$p\"; exit $rc",
                  with_stderr);
}

/// Why Chromium cannot be used here, or "" when it can (it printed a page's DOM).
std::string chromium_problem() {
  static const std::string problem = [] {
    const test::ShellRun where = test::sh("command -v chromium", false);
    if (where.exit_code != 0) return std::string("chromium is not installed (Debian package chromium; tools/setup)");
    const test::ShellRun r = chromium("--dump-dom about:blank", 120);
    if (r.exit_code != 0 || r.out.find("<body") == std::string::npos) {
      return "chromium does not start here (exit " + std::to_string(r.exit_code) + ")";
    }
    return std::string();
  }();
  return problem;
}

#define REQUIRE_CHROMIUM()                                              \
  do {                                                                  \
    const std::string why = chromium_problem();                         \
    if (!why.empty()) GTEST_SKIP() << "no headless browser: " << why;   \
  } while (0)

std::string read_file(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// The status element's JSON from a DOM dump of the page.
nlohmann::json page_status(const std::string& dom) {
  const auto id = dom.find("id=\"coweld-status\"");
  if (id == std::string::npos) return nullptr;
  const auto a = dom.find('>', id) + 1;
  const auto b = dom.find("</pre>", a);
  std::string text = dom.substr(a, b - a);
  for (const auto& [entity, c] : std::vector<std::pair<std::string, std::string>>{{"&quot;", "\""}, {"&lt;", "<"}, {"&gt;", ">"}, {"&amp;", "&"}}) {
    for (auto p = text.find(entity); p != std::string::npos; p = text.find(entity, p + 1)) text.replace(p, entity.size(), c);
  }
  return nlohmann::json::parse(text, nullptr, false);
}

nlohmann::json load_in_chromium(const fs::path& page, const std::string& hash = "") {
  const test::ShellRun r = chromium("--window-size=1280,800 --virtual-time-budget=15000 --dump-dom 'file://" +
                                    fs::absolute(page).string() + hash + "'");
  EXPECT_EQ(r.exit_code, 0);
  return page_status(r.out);
}

/// A decoded 8-bit RGB or RGBA PNG.
struct Image {
  std::uint32_t width = 0, height = 0;
  int channels = 0;
  std::vector<std::uint8_t> pixels;  // rows top to bottom, channels interleaved
};

std::uint32_t be32(const std::string& s, std::size_t at) {
  return (std::uint32_t{static_cast<unsigned char>(s[at])} << 24) | (std::uint32_t{static_cast<unsigned char>(s[at + 1])} << 16) |
         (std::uint32_t{static_cast<unsigned char>(s[at + 2])} << 8) | std::uint32_t{static_cast<unsigned char>(s[at + 3])};
}

/// PNG decoding (chunks, zlib, the five row filters) for the screenshots; fails the test on
/// anything else than 8-bit RGB/RGBA, non-interlaced.
Image decode_png(const std::string& png) {
  Image img;
  if (png.size() < 8 || png.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) {
    ADD_FAILURE() << "not a PNG";
    return img;
  }
  std::string idat;
  int depth = 0, type = 0, interlace = 0;
  for (std::size_t at = 8; at + 12 <= png.size();) {
    const std::uint32_t len = be32(png, at);
    const std::string kind = png.substr(at + 4, 4);
    if (kind == "IHDR") {
      img.width = be32(png, at + 8);
      img.height = be32(png, at + 12);
      depth = static_cast<unsigned char>(png[at + 16]);
      type = static_cast<unsigned char>(png[at + 17]);
      interlace = static_cast<unsigned char>(png[at + 20]);
    } else if (kind == "IDAT") {
      idat += png.substr(at + 8, len);
    }
    at += 12 + len;
  }
  if (depth != 8 || (type != 2 && type != 6) || interlace != 0) {
    ADD_FAILURE() << "PNG of depth " << depth << ", colour type " << type << ", interlace " << interlace;
    return img;
  }
  img.channels = type == 6 ? 4 : 3;
  const std::size_t stride = std::size_t{img.width} * static_cast<std::size_t>(img.channels);
  std::vector<std::uint8_t> raw((stride + 1) * img.height);
  uLongf raw_size = raw.size();
  if (uncompress(raw.data(), &raw_size, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) != Z_OK ||
      raw_size != raw.size()) {
    ADD_FAILURE() << "PNG data does not inflate to " << raw.size() << " bytes";
    return img;
  }
  img.pixels.assign(stride * img.height, 0);
  const auto bpp = static_cast<std::size_t>(img.channels);
  for (std::size_t y = 0; y < img.height; ++y) {
    const std::uint8_t filter = raw[y * (stride + 1)];
    const std::uint8_t* in = &raw[y * (stride + 1) + 1];
    std::uint8_t* out = &img.pixels[y * stride];
    const std::uint8_t* up = y > 0 ? &img.pixels[(y - 1) * stride] : nullptr;
    for (std::size_t x = 0; x < stride; ++x) {
      const int a = x >= bpp ? out[x - bpp] : 0, b = up ? up[x] : 0, c = (up && x >= bpp) ? up[x - bpp] : 0;
      int v = in[x];
      switch (filter) {
        case 0: break;
        case 1: v += a; break;
        case 2: v += b; break;
        case 3: v += (a + b) / 2; break;
        case 4: {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          v += (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
          break;
        }
        default: ADD_FAILURE() << "PNG row filter " << int{filter}; return img;
      }
      out[x] = static_cast<std::uint8_t>(v & 0xFF);
    }
  }
  return img;
}

struct Colours {
  std::size_t distinct = 0;
  double share_of_commonest = 0.0;  // the background's share, for a drawn scene well below 1
};

Colours colours(const Image& img) {
  std::unordered_map<std::uint32_t, std::size_t> n;
  const std::size_t pixels = std::size_t{img.width} * img.height;
  for (std::size_t i = 0; i < pixels; ++i) {
    const std::uint8_t* p = &img.pixels[i * static_cast<std::size_t>(img.channels)];
    ++n[(std::uint32_t{p[0]} << 16) | (std::uint32_t{p[1]} << 8) | p[2]];
  }
  std::size_t most = 0;
  for (const auto& [c, k] : n) most = std::max(most, k);
  return {n.size(), pixels > 0 ? static_cast<double>(most) / static_cast<double>(pixels) : 1.0};
}

void expect_drawn(const fs::path& png, std::uint32_t w, std::uint32_t h) {
  const Image img = decode_png(read_file(png));
  EXPECT_EQ(img.width, w) << png;
  EXPECT_EQ(img.height, h) << png;
  const Colours c = colours(img);
  EXPECT_GT(c.distinct, 200u) << png << ": a blank or flat screenshot";
  EXPECT_LT(c.share_of_commonest, 0.97) << png << ": nearly all one colour";
}

const fs::path& paper_page() {
  static const test::TempDir dir("coweld-test-view");
  static const fs::path page = [] {
    const fs::path p = dir.path() / "view.html";
    const test::ShellRun r = coweld(std::string("view ") + COWELD_PAPER_JOB + " --cell paper -o " + p.string());
    EXPECT_EQ(r.exit_code, 0) << r.out;
    return p;
  }();
  return page;
}

TEST(CliView, WritesOneSelfContainedPage) {
  const fs::path& page = paper_page();
  ASSERT_TRUE(fs::is_regular_file(page));
  const std::string html = read_file(page);
  EXPECT_NE(html.find("REVISION=\"111\""), std::string::npos) << "three.js r111 inlined";
  EXPECT_NE(html.find("id=\"coweld-scene\""), std::string::npos);
  // Nothing is fetched: no external script, style, image or link of any kind.
  for (const char* s : {"src=\"http", "src='http", "href=\"http", "<link", "@import", "src=\"//"}) {
    EXPECT_EQ(html.find(s), std::string::npos) << s;
  }
  EXPECT_GT(html.size(), 850000u);     // three.min.js alone is 850 kB
  EXPECT_LT(html.size(), 6000000u);    // the scene stays small: a few bytes a value
}

TEST(CliView, PaperPageRunsInChromiumWithTheJobsCounts) {
  REQUIRE_CHROMIUM();
  const Job& job = test::paper_job();
  const nlohmann::json s = load_in_chromium(paper_page());
  ASSERT_TRUE(s.is_object()) << "no status element in the DOM";
  EXPECT_TRUE(s["errors"].empty()) << s.dump();
  EXPECT_TRUE(s["ok"].get<bool>()) << s.dump();
  EXPECT_EQ(s["robots"].get<std::size_t>(), job.robots.size());
  EXPECT_EQ(s["samples"].get<std::size_t>(), job.samples.size());
  EXPECT_EQ(s["events"].get<std::size_t>(), job.events.size());
  // The page's FK (nested link frames) against the C++ capsules at the reference samples.
  EXPECT_GE(s["reference_samples"].get<int>(), 3);
  EXPECT_LT(s["fk_max_error_m"].get<double>(), 1e-9);
  // A drawn first frame: WebGL's own pixels, well above a few stray lines.
  const auto canvas = s["canvas"];
  const double pixels = canvas[0].get<double>() * canvas[1].get<double>();
  EXPECT_GT(s["nonbackground_pixels"].get<double>(), 0.03 * pixels) << s.dump();
  // The check the page carries is `coweld check`'s at the same step.
  const test::ShellRun c = coweld(std::string("check ") + COWELD_PAPER_JOB + " --cell paper --every 10 --json", false);
  ASSERT_EQ(c.exit_code, 1) << "the paper layout collides (README)";
  const auto cj = nlohmann::json::parse(c.out);
  EXPECT_EQ(s["check"]["spans"].get<std::size_t>(), cj["spans"].size());
  EXPECT_EQ(s["check"]["classes"].get<int>(), 4);
}

TEST(CliView, TheHashPicksTheSample) {
  REQUIRE_CHROMIUM();
  const Job& job = test::paper_job();
  const nlohmann::json s = load_in_chromium(paper_page(), "#t=12.5");
  ASSERT_TRUE(s.is_object());
  EXPECT_TRUE(s["ok"].get<bool>()) << s.dump();
  const auto k = static_cast<std::size_t>(std::lround((12.5 - job.samples.front().t) / job.header.period));
  EXPECT_EQ(s["sample"].get<std::size_t>(), k);
  const nlohmann::json n = load_in_chromium(paper_page(), "#sample=7000");
  EXPECT_EQ(n["sample"].get<std::size_t>(), 7000u);
}

TEST(CliView, PlaysNoFasterThanRealTime) {
  REQUIRE_CHROMIUM();
  const Job& job = test::paper_job();
  const auto t0 = std::chrono::steady_clock::now();
  const nlohmann::json s = load_in_chromium(paper_page(), "#t=10&play");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(s.is_object());
  EXPECT_TRUE(s["ok"].get<bool>()) << s.dump();
  // It played: the sample moved on from t = 10 s, by at most the browser's whole wall time.
  const double played = s["t"].get<double>() - 10.0;
  EXPECT_GT(played, 0.0) << s.dump();
  EXPECT_LE(played, wall + 2.0 * job.header.period) << s.dump();
}

TEST(CliView, ScreenshotIsDrawn) {
  REQUIRE_CHROMIUM();
  const test::TempDir dir("coweld-test-view-shot");
  const fs::path png = dir.path() / "shot.png";
  const test::ShellRun r = chromium("--window-size=1000,700 --virtual-time-budget=15000 --screenshot=" + png.string() +
                                    " 'file://" + fs::absolute(paper_page()).string() + "#sample=6000'",
                                    300, true);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  expect_drawn(png, 1000, 700);
}

TEST(CliView, PngWritesTheStills) {
  REQUIRE_CHROMIUM();
  const test::TempDir dir("coweld-test-view-png");
  const fs::path out = dir.path() / "stills";
  const test::ShellRun r = coweld(std::string("view ") + COWELD_PAPER_JOB + " --cell paper --every 50 --png " + out.string() +
                                  " --window-size 800,600");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(fs::is_regular_file(out / "view.html"));
  for (const char* name : {"start.png", "mid-weld.png", "mid-weld-workpiece.png", "min-clearance.png"}) {
    ASSERT_TRUE(fs::is_regular_file(out / name)) << name << "\n" << r.out;
    expect_drawn(out / name, 800, 600);
    EXPECT_NE(r.out.find(std::string("still         ") + (out / name).string()), std::string::npos) << r.out;
  }
  EXPECT_NE(read_file(out / "start.png"), read_file(out / "mid-weld.png")) << "the stills show different samples";
}

TEST(CliView, MapVoxelsAreCappedAndSaidSo) {
  REQUIRE_CHROMIUM();
  const test::TempDir dir("coweld-test-view-map");
  const fs::path bt = dir.path() / "paper.bt";
  ASSERT_EQ(coweld("map paper --resolution 0.04 -o " + bt.string()).exit_code, 0);
  const fs::path page = dir.path() / "map.html";
  const test::ShellRun r = coweld(std::string("view ") + COWELD_PAPER_JOB + " --cell paper --no-check --map " + bt.string() +
                                  " --max-voxels 100 -o " + page.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find(": 100 of "), std::string::npos) << r.out;
  const nlohmann::json s = load_in_chromium(page);
  ASSERT_TRUE(s.is_object());
  EXPECT_TRUE(s["ok"].get<bool>()) << s.dump();
  EXPECT_EQ(s["voxels"].get<int>(), 100);
  EXPECT_EQ(s["check"], nullptr);
}

TEST(CliView, ShowsASimReport) {
  REQUIRE_CHROMIUM();
  const test::TempDir dir("coweld-test-view-sim");
  const fs::path report = dir.path() / "sim";
  const test::ShellRun sim = coweld(std::string("sim ") + COWELD_PAPER_JOB + " --report " + report.string());
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  const fs::path page = dir.path() / "sim.html";
  const test::ShellRun r = coweld(std::string("view ") + COWELD_PAPER_JOB + " --cell paper --no-check --report " +
                                  report.string() + " -o " + page.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json s = load_in_chromium(page, "#t=40");
  ASSERT_TRUE(s.is_object());
  EXPECT_TRUE(s["ok"].get<bool>()) << s.dump();
  // 70.8 s of series thinned to one point each 20 ms or more.
  EXPECT_GT(s["trace_points"].get<int>(), 3000);
  EXPECT_LT(s["trace_points"].get<int>(), 3600);
}

/// A recorded run as `coweld log record` writes it (COWELD_TELEMETRY events in an LCM log):
/// `n` samples 0.1 s apart along the job, each robot at the job's joints plus `offset`.
void write_run_log(const fs::path& file, const Job& job, int n, double offset) {
  lcm::LogFile log(file.string(), "w");
  ASSERT_TRUE(log.good());
  for (int i = 0; i < n; ++i) {
    coweld_lcm::telemetry_t t{};
    t.cycle = i * 20;
    t.job_time = 0.1 * i;
    t.t = t.job_time;
    t.decimation = 20;
    t.robot_count = static_cast<std::int8_t>(job.robots.size());
    t.transfer_count = 2;
    const std::size_t k = static_cast<std::size_t>(std::lround(t.job_time / job.header.period));
    for (std::size_t r = 0; r < job.robots.size(); ++r) {
      std::vector<double> q(6);
      for (int a = 0; a < 6; ++a) q[static_cast<std::size_t>(a)] = job.samples[k].robots[r].q[a] + offset;
      t.q.push_back(q);
      t.q_cmd.push_back(q);
      t.wrench.push_back({0.0, 0.0, r < 2 ? 15.0 : 0.0, 0.0, 0.0, 0.0});
      t.internal_error.push_back({r < 2 ? 0.3 : 0.0, r < 2 ? 0.4 : 0.0, 0.0, 0.0, 0.0, 0.0});
      t.following_error.push_back(0.0);
      t.following_ratio.push_back(0.0);
    }
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(t.getEncodedSize()));
    ASSERT_EQ(t.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
    lcm::LogEvent e;
    e.eventnum = i;
    e.timestamp = 1000000LL * i;
    e.channel = link::kTelemetryChannel;
    e.datalen = static_cast<std::int32_t>(bytes.size());
    e.data = bytes.data();
    ASSERT_EQ(log.writeEvent(&e), 0);
  }
}

TEST(CliView, ShowsARecordedRun) {
  REQUIRE_CHROMIUM();
  const Job& job = test::paper_job();
  const test::TempDir dir("coweld-test-view-log");
  const fs::path log = dir.path() / "run.lcmlog";
  write_run_log(log, job, 40, 0.01);
  const fs::path page = dir.path() / "log.html";
  const test::ShellRun r = coweld(std::string("view ") + COWELD_PAPER_JOB + " --cell paper --no-check --log " + log.string() +
                                  " -o " + page.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("run log " + log.string() + ": 40 points"), std::string::npos) << r.out;
  const nlohmann::json s = load_in_chromium(page, "#t=1");
  ASSERT_TRUE(s.is_object());
  EXPECT_TRUE(s["ok"].get<bool>()) << s.dump();
  EXPECT_EQ(s["trace_points"].get<int>(), 40);
  // The page's panel at t = 1 s: the recording's joints (0.01 rad = 0.573 deg off the plan)
  // and force error |(0.3, 0.4, 0)| = 0.5 N.
  const test::ShellRun dom = chromium("--virtual-time-budget=15000 --dump-dom 'file://" + page.string() + "#t=1'");
  const auto panel = dom.out.find("id=\"panel\"");
  ASSERT_NE(panel, std::string::npos);
  const std::string text = dom.out.substr(panel, dom.out.find("id=\"timeline\"") - panel);
  EXPECT_NE(text.find("measured"), std::string::npos);
  EXPECT_NE(text.find("<td>0.500</td>"), std::string::npos) << text.substr(0, 4000);
  EXPECT_NE(text.find("<td>15.000</td>"), std::string::npos);
  // Robot1's J1 at t = 1 s, planned and measured, as the page prints them.
  const double q1 = job.samples[200].robots[0].q[0] * 180.0 / 3.14159265358979323846;
  char planned[32], measured[32];
  std::snprintf(planned, sizeof planned, "<td>%.3f</td>", q1);
  std::snprintf(measured, sizeof measured, "<td>%.3f</td>", q1 + 0.01 * 180.0 / 3.14159265358979323846);
  EXPECT_NE(text.find(planned), std::string::npos) << planned;
  EXPECT_NE(text.find(measured), std::string::npos) << measured;
}

TEST(CliView, ErrorsNameTheFileAndFollowTheExitCodes) {
  const test::TempDir dir("coweld-test-view-err");
  const std::string page = " -o " + (dir.path() / "x.html").string();
  const std::string job = std::string(" ") + COWELD_PAPER_JOB + " --cell paper --no-check";
  test::ShellRun r = coweld("view " + (dir.path() / "missing.job").string() + page);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("missing.job"), std::string::npos) << r.out;
  r = coweld("view" + job + " --report a --log b" + page);
  EXPECT_EQ(r.exit_code, 2) << r.out;
  r = coweld("view" + job);
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("-o FILE.html"), std::string::npos) << r.out;
  r = coweld("view" + job + " --three " + (dir.path() / "no-three.js").string() + page);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("no-three.js: three.js not found (Debian package libjs-three"), std::string::npos) << r.out;
  r = coweld("view" + job + " --report " + (dir.path() / "no-report").string() + page);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("no-report: not a directory"), std::string::npos) << r.out;
  r = coweld("view" + job + " --log " + (dir.path() / "no.lcmlog").string() + page);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("no.lcmlog"), std::string::npos) << r.out;
  r = coweld("view" + job + " --window-size 10,10" + page);
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_FALSE(fs::exists(dir.path() / "x.html"));
}

}  // namespace
}  // namespace coweld

// tools/flash --target-root: the firmware bundle into a board's root file system, here a
// temporary folder. A coweld-fw .deb made here with dpkg-deb (a stub program, the real unit)
// goes in and out: the files land where the package puts them, the config and key under
// etc/coweld, the manifest lists exactly the installed files; a tampered or missing file is
// named by --verify; a newer installed version is refused without --force. The build tree's
// bundle (cmake --install) where coweld-fw is built, and `systemd-analyze verify` of the unit.
// The controller's secret key (--controller-key): 0600, owned by the root's coweld user or
// handed to it at first boot by a tmpfiles.d line, refused when others may read the source.
#include "common/link/signing.hpp"
#include "support/shell_run.hpp"
#include "support/temp_dir.hpp"
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace {
namespace fs = std::filesystem;

const fs::path kSource = fs::path(COWELD_DATA_DIR).parent_path();
const std::string kFlash = (kSource / "tools" / "flash").string();

using coweld::test::ShellRun;
using coweld::test::sh;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A TempDir named after this test file.
struct TempDir : coweld::test::TempDir {
  TempDir() : coweld::test::TempDir("coweld-flash") {}
};

// A coweld-fw package of `version` with the files the real one has at the same paths.
fs::path make_deb(const fs::path& dir, const std::string& version, const std::string& arch = "all") {
  const fs::path pkg = dir / ("pkg-" + version + "-" + arch);
  fs::create_directories(pkg / "DEBIAN");
  fs::create_directories(pkg / "usr" / "bin");
  fs::create_directories(pkg / "usr" / "lib" / "systemd" / "system");
  fs::create_directories(pkg / "usr" / "share" / "coweld" / "controllers");
  std::ofstream(pkg / "usr" / "bin" / "coweld-fw") << "#!/bin/sh\necho coweld-fw " << version << "\n";
  fs::permissions(pkg / "usr" / "bin" / "coweld-fw", fs::perms::owner_all | fs::perms::group_read |
                                                          fs::perms::group_exec | fs::perms::others_read |
                                                          fs::perms::others_exec);
  fs::copy_file(kSource / "data" / "systemd" / "coweld-fw.service",
                pkg / "usr" / "lib" / "systemd" / "system" / "coweld-fw.service");
  fs::copy_file(kSource / "data" / "controllers" / "paper-linux.yaml",
                pkg / "usr" / "share" / "coweld" / "controllers" / "paper-linux.yaml");
  std::ofstream(pkg / "DEBIAN" / "control") << "Package: coweld-fw\nVersion: " << version
                                            << "\nArchitecture: " << arch
                                            << "\nMaintainer: t <t@localhost>\nDescription: test\n";
  const fs::path deb = dir / ("coweld-fw_" + version + "_" + arch + ".deb");
  const ShellRun r = sh("dpkg-deb --root-owner-group -b " + q(pkg) + " " + q(deb));
  if (r.exit_code != 0) throw std::runtime_error("dpkg-deb: " + r.out);
  return deb;
}

struct Fixture {
  TempDir dir;
  fs::path root, key, controller_key, config;
  Fixture() {
    root = dir.path() / "root";
    fs::create_directories(root);
    key = dir.path() / "cell-host.pub";
    std::ofstream(key) << std::string(64, 'b') << "\n";
    controller_key = dir.path() / "board.key";  // as coweld key gen --controller writes it: 0600
    coweld::write_secret_key_file(controller_key, coweld::generate_key_pair().secret_key);
    config = kSource / "data" / "controllers" / "paper-linux.yaml";
  }
};

struct stat stat_of(const fs::path& p) {
  struct stat st {};
  EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
  return st;
}

// The paths of the manifest (sha256sum format), and of the regular files under root.
std::set<std::string> manifest_paths(const fs::path& root) {
  std::set<std::string> out;
  std::istringstream in(slurp(root / "var/lib/coweld/manifest.sha256"));
  for (std::string line; std::getline(in, line);) {
    EXPECT_EQ(line.find("  "), 64u) << line;  // 64 hex digits, two spaces, the path
    out.insert(line.substr(66));
  }
  return out;
}

std::set<std::string> files_under(const fs::path& root) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file() && !e.is_symlink()) out.insert(fs::relative(e.path(), root).string());
  }
  return out;
}

bool have_dpkg() { return sh("command -v dpkg-deb && command -v dpkg && command -v sha256sum").exit_code == 0; }

TEST(FlashRoot, RoundTripTamperAndVersions) {
  if (!have_dpkg()) GTEST_SKIP() << "needs dpkg-deb, dpkg and sha256sum";
  Fixture f;
  const fs::path deb = make_deb(f.dir.path(), "0.1.0");
  const std::string none = " --build-dir " + q(f.dir.path() / "no-build");
  const ShellRun in = sh(kFlash + " --target-root " + q(f.root) + " --deb " + q(deb) + " --config " + q(f.config) +
                         " --key " + q(f.key) + " --controller-key " + q(f.controller_key) + none);
  ASSERT_EQ(in.exit_code, 0) << in.out;
  EXPECT_TRUE(has(in.out, "files match")) << in.out;
  // paper-linux.yaml says controller_secret_key_file: controller.key. The root has no coweld
  // user yet (systemd-sysusers makes it at the first boot): root owns the key, 0600, and a
  // tmpfiles.d line gives it to coweld at boot.
  const fs::path installed_key = f.root / "etc/coweld/controller.key";
  EXPECT_EQ(slurp(installed_key), slurp(f.controller_key));
  EXPECT_EQ(stat_of(installed_key).st_mode & 07777, 0600u);
  EXPECT_TRUE(has(slurp(f.root / "etc/tmpfiles.d/coweld-controller-key.conf"),
                  "\nz /etc/coweld/controller.key 0600 coweld coweld -\n"));
  // Where the package and the provisioning put things.
  EXPECT_EQ(slurp(f.root / "usr/bin/coweld-fw"), "#!/bin/sh\necho coweld-fw 0.1.0\n");
  EXPECT_EQ(slurp(f.root / "etc/coweld/controller.yaml"), slurp(f.config));
  // paper-linux.yaml says host_public_key_file: host.pub, so that is the key's name there.
  EXPECT_EQ(slurp(f.root / "etc/coweld/host.pub"), slurp(f.key));
  EXPECT_EQ(slurp(f.root / "var/lib/coweld/version"), "0.1.0\n");
  EXPECT_EQ(fs::read_symlink(f.root / "etc/systemd/system/multi-user.target.wants/coweld-fw.service"),
            "/usr/lib/systemd/system/coweld-fw.service");
  // The manifest lists every installed file, nothing else (itself excepted).
  std::set<std::string> files = files_under(f.root);
  files.erase("var/lib/coweld/manifest.sha256");
  EXPECT_EQ(manifest_paths(f.root), files);
  EXPECT_TRUE(files.count("usr/lib/systemd/system/coweld-fw.service")) << in.out;
  EXPECT_TRUE(files.count("etc/coweld/controller.key")) << in.out;
  // Its sums are the files' own (sha256sum of one file, recomputed here).
  const ShellRun sum = sh("cd " + q(f.root) + " && sha256sum usr/bin/coweld-fw");
  EXPECT_TRUE(has(slurp(f.root / "var/lib/coweld/manifest.sha256"), sum.out)) << sum.out;

  const std::string verify = kFlash + " --target-root " + q(f.root) + " --verify";
  EXPECT_EQ(sh(verify).exit_code, 0);
  // Tampered and missing files are named.
  std::ofstream(f.root / "usr/bin/coweld-fw", std::ios::app) << "rm -rf /\n";
  fs::remove(f.root / "etc/coweld/host.pub");
  const ShellRun bad = sh(verify);
  EXPECT_EQ(bad.exit_code, 1) << bad.out;
  EXPECT_TRUE(has(bad.out, "usr/bin/coweld-fw: FAILED")) << bad.out;
  EXPECT_TRUE(has(bad.out, "etc/coweld/host.pub: FAILED")) << bad.out;
  EXPECT_FALSE(has(bad.out, "controller.yaml")) << bad.out;

  // A newer version installed: refused, nothing touched; --force replaces it.
  const fs::path newer = make_deb(f.dir.path(), "0.2.0~rc1");
  ASSERT_EQ(sh(kFlash + " --target-root " + q(f.root) + " --deb " + q(newer) + none).exit_code, 0);
  EXPECT_EQ(slurp(f.root / "var/lib/coweld/version"), "0.2.0~rc1\n");
  // Not given again, the config is kept (and the key, re-provisioned here).
  EXPECT_EQ(slurp(f.root / "etc/coweld/controller.yaml"), slurp(f.config));
  const ShellRun old = sh(kFlash + " --target-root " + q(f.root) + " --deb " + q(deb) + " --key " + q(f.key) + none);
  EXPECT_EQ(old.exit_code, 1) << old.out;
  EXPECT_TRUE(has(old.out, "coweld-fw 0.2.0~rc1, newer than 0.1.0")) << old.out;
  EXPECT_TRUE(has(old.out, "--force")) << old.out;
  EXPECT_EQ(slurp(f.root / "usr/bin/coweld-fw"), "#!/bin/sh\necho coweld-fw 0.2.0~rc1\n");
  EXPECT_FALSE(fs::exists(f.root / "etc/coweld/host.pub")) << "a refused flash changes nothing";
  const ShellRun forced =
      sh(kFlash + " --target-root " + q(f.root) + " --deb " + q(deb) + " --key " + q(f.key) + " --force" + none);
  ASSERT_EQ(forced.exit_code, 0) << forced.out;
  EXPECT_EQ(slurp(f.root / "usr/bin/coweld-fw"), "#!/bin/sh\necho coweld-fw 0.1.0\n");
  EXPECT_EQ(slurp(f.root / "etc/coweld/host.pub"), slurp(f.key));
  EXPECT_EQ(sh(verify).exit_code, 0);
  // The same version again is no downgrade.
  EXPECT_EQ(sh(kFlash + " --target-root " + q(f.root) + " --deb " + q(deb) + none).exit_code, 0);
  // Not given again, the controller key is kept, with its mode and its tmpfiles.d line.
  EXPECT_EQ(slurp(installed_key), slurp(f.controller_key));
  EXPECT_EQ(stat_of(installed_key).st_mode & 07777, 0600u);
  EXPECT_TRUE(fs::exists(f.root / "etc/tmpfiles.d/coweld-controller-key.conf"));
  EXPECT_EQ(sh(verify).exit_code, 0);
}

// A root that knows the service user (a board that has booted once): the controller key is its
// file at once, 0600, and no tmpfiles.d line is needed. A secret key that group or others may
// read is refused before anything is installed, naming the file.
TEST(FlashRoot, ControllerKeyBelongsToTheServiceUserAndMustBePrivate) {
  if (!have_dpkg()) GTEST_SKIP() << "needs dpkg-deb, dpkg and sha256sum";
  if (::geteuid() != 0) GTEST_SKIP() << "chown to another user needs root";
  Fixture f;
  const fs::path deb = make_deb(f.dir.path(), "0.1.0");
  const std::string none = " --build-dir " + q(f.dir.path() / "no-build");
  fs::create_directories(f.root / "etc");
  std::ofstream(f.root / "etc/passwd") << "root:x:0:0:root:/root:/bin/bash\n"
                                       << "coweld:x:991:993:coweld controller:/var/lib/coweld:/usr/sbin/nologin\n";
  const ShellRun in = sh(kFlash + " --target-root " + q(f.root) + " --deb " + q(deb) + " --config " + q(f.config) +
                         " --key " + q(f.key) + " --controller-key " + q(f.controller_key) + none);
  ASSERT_EQ(in.exit_code, 0) << in.out;
  const struct stat st = stat_of(f.root / "etc/coweld/controller.key");
  EXPECT_EQ(st.st_mode & 07777, 0600u);
  EXPECT_EQ(st.st_uid, 991u);
  EXPECT_EQ(st.st_gid, 993u);
  EXPECT_FALSE(fs::exists(f.root / "etc/tmpfiles.d/coweld-controller-key.conf"));

  const fs::path leaky = f.dir.path() / "leaky.key";
  fs::copy_file(f.controller_key, leaky);
  fs::permissions(leaky, fs::perms::others_read, fs::perm_options::add);
  const fs::path empty = f.dir.path() / "empty";
  fs::create_directories(empty);
  const ShellRun refused = sh(kFlash + " --target-root " + q(empty) + " --deb " + q(deb) + " --config " + q(f.config) +
                              " --controller-key " + q(leaky) + none);
  EXPECT_EQ(refused.exit_code, 2) << refused.out;
  EXPECT_TRUE(has(refused.out, leaky.string())) << refused.out;
  EXPECT_TRUE(has(refused.out, "mode 604")) << refused.out;
  EXPECT_TRUE(fs::is_empty(empty)) << "a refused flash installs nothing";
}

TEST(FlashRoot, CpuZeroGetsADropInAndMistakesAreRefused) {
  if (!have_dpkg()) GTEST_SKIP() << "needs dpkg-deb, dpkg and sha256sum";
  Fixture f;
  const fs::path deb = make_deb(f.dir.path(), "0.1.0");
  std::string text = slurp(f.config);
  const auto at = text.find("cpu: 1");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 6, "cpu: 0");
  const fs::path cfg0 = f.dir.path() / "cpu0.yaml";
  std::ofstream(cfg0) << text;
  const std::string none = " --build-dir " + q(f.dir.path() / "no-build");
  const ShellRun r = sh(kFlash + " --target-root " + q(f.root) + " --deb " + q(deb) + " --config " + q(cfg0) + none);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string dropin = slurp(f.root / "etc/systemd/system/coweld-fw.service.d/10-cpu.conf");
  EXPECT_TRUE(has(dropin, "CPUAffinity=1")) << dropin;
  EXPECT_TRUE(has(r.out, "no --key")) << r.out;  // the config names host.pub, none was given

  // A dry run touches nothing.
  const fs::path empty = f.dir.path() / "empty";
  fs::create_directories(empty);
  const ShellRun dry = sh(kFlash + " --target-root " + q(empty) + " --deb " + q(deb) + " --dry-run" + none);
  EXPECT_EQ(dry.exit_code, 0) << dry.out;
  EXPECT_TRUE(has(dry.out, "dpkg-deb -x")) << dry.out;
  EXPECT_TRUE(fs::is_empty(empty));
  EXPECT_EQ(sh(kFlash + " --target-root " + q(empty) + " --verify").exit_code, 1);
  EXPECT_EQ(sh(kFlash + " --target-root " + q(empty) + " --board b").exit_code, 2);
  EXPECT_EQ(sh(kFlash + " --verify").exit_code, 2);
  EXPECT_EQ(sh(kFlash + " --target-root " + q(f.dir.path() / "nowhere") + " --deb " + q(deb)).exit_code, 2);
  EXPECT_EQ(sh(kFlash + " --target-root " + q(empty) + none).exit_code, 2);  // no bundle
  EXPECT_EQ(sh(kFlash + " --ssh nouser").exit_code, 2);
}

// An arm64 package (tools/run package-arm64) into the root of a Debian system of another
// architecture is refused; into an arm64 one it goes, and a build tree whose coweld-fw cannot
// run here (cross-built: a stub that fails stands for it) does not stop it: the config is then
// left to the board's preflight.
TEST(FlashRoot, ArchitectureOfTheRootAndACrossBuiltTree) {
  if (!have_dpkg()) GTEST_SKIP() << "needs dpkg-deb, dpkg and sha256sum";
  Fixture f;
  const fs::path deb = make_deb(f.dir.path(), "0.1.0", "arm64");
  const auto dpkg_status = [&](const std::string& libc_arch) {
    fs::create_directories(f.root / "var/lib/dpkg");
    std::ofstream(f.root / "var/lib/dpkg/status")
        << "Package: tzdata\nStatus: install ok installed\nArchitecture: all\n\n"
        << "Package: libc6\nStatus: install ok installed\nArchitecture: " << libc_arch << "\n\n";
  };
  const fs::path cross = f.dir.path() / "build-arm64";
  fs::create_directories(cross / "firmware");
  std::ofstream(cross / "firmware" / "coweld-fw") << "#!/bin/sh\nexit 126\n";
  fs::permissions(cross / "firmware" / "coweld-fw", fs::perms::owner_all);
  const std::string args = " --target-root " + q(f.root) + " --deb " + q(deb) + " --config " + q(f.config) +
                           " --key " + q(f.key) + " --build-dir " + q(cross);

  dpkg_status("amd64");
  const ShellRun refused = sh(kFlash + args);
  EXPECT_EQ(refused.exit_code, 1) << refused.out;
  EXPECT_TRUE(has(refused.out, "for amd64")) << refused.out;
  EXPECT_TRUE(has(refused.out, "is for arm64")) << refused.out;
  EXPECT_FALSE(fs::exists(f.root / "usr/bin/coweld-fw")) << "a refused flash installs nothing";

  dpkg_status("arm64");
  const ShellRun in = sh(kFlash + args);
  ASSERT_EQ(in.exit_code, 0) << in.out;
  EXPECT_TRUE(has(in.out, "does not run on this machine")) << in.out;
  EXPECT_FALSE(has(in.out, "--check-config")) << in.out;
  EXPECT_EQ(slurp(f.root / "etc/coweld/controller.yaml"), slurp(f.config));
  EXPECT_EQ(sh(kFlash + " --target-root " + q(f.root) + " --verify").exit_code, 0);
}

// The build tree's bundle: the same files `cpack` would put in the .deb, the config checked by
// the built coweld-fw before it is installed.
TEST(FlashRoot, FromTheBuildTree) {
  const fs::path fw = COWELD_FW;
  const fs::path build = fw.parent_path().parent_path();
  if (!fs::exists(fw) || !fs::exists(build / "cmake_install.cmake")) GTEST_SKIP() << fw << " is not built";
  if (sh("command -v sha256sum && command -v dpkg").exit_code != 0) GTEST_SKIP() << "needs sha256sum, dpkg";
  Fixture f;
  const ShellRun r = sh(kFlash + " --target-root " + q(f.root) + " --build-dir " + q(build) + " --config " +
                        q(f.config) + " --key " + q(f.key) + " --controller-key " + q(f.controller_key));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "--check-config")) << r.out;
  for (const char* p : {"usr/bin/coweld-fw", "usr/lib/systemd/system/coweld-fw.service",
                        "usr/share/coweld/controllers/paper-linux.yaml", "usr/share/coweld/tools/preflight",
                        "etc/coweld/controller.yaml", "etc/coweld/host.pub", "etc/coweld/controller.key",
                        "var/lib/coweld/version"}) {
    EXPECT_TRUE(fs::exists(f.root / p)) << p << "\n" << r.out;
  }
  EXPECT_EQ(sh("cmp " + q(fw) + " " + q(f.root / "usr/bin/coweld-fw")).exit_code, 0);
  EXPECT_EQ(sh(kFlash + " --target-root " + q(f.root) + " --verify").exit_code, 0);
  // A config that does not check is not installed.
  const fs::path bad = f.dir.path() / "bad.yaml";
  std::ofstream(bad) << "format: coweld-fw/1\nperiod: 7\n";
  const ShellRun refused = sh(kFlash + " --target-root " + q(f.root) + " --build-dir " + q(build) + " --config " + q(bad));
  EXPECT_EQ(refused.exit_code, 2) << refused.out;
  EXPECT_EQ(slurp(f.root / "etc/coweld/controller.yaml"), slurp(f.config));
}

// The shipped unit: what the issue asks of it, and systemd's own parser finds nothing to say.
TEST(SystemdUnit, HasTheRealTimeSettingsAndVerifies) {
  const std::string unit = slurp(kSource / "data" / "systemd" / "coweld-fw.service");
  for (const char* line : {"LimitRTPRIO=95", "LimitMEMLOCK=infinity", "CPUAffinity=0", "Restart=on-failure",
                           "ConfigurationDirectory=coweld", "StateDirectory=coweld", "User=coweld"}) {
    EXPECT_TRUE(has(unit, std::string("\n") + line + "\n")) << line;
  }
  EXPECT_TRUE(has(unit, "/etc/coweld/host.pub")) << "the place of the host key is documented";
  if (sh("command -v systemd-analyze").exit_code != 0) GTEST_SKIP() << "systemd-analyze is not installed";
  TempDir dir;
  // ExecStart must name an executable that exists here: a stub at a path of this machine.
  const fs::path stub = dir.path() / "coweld-fw";
  std::ofstream(stub) << "#!/bin/sh\nexit 0\n";
  fs::permissions(stub, fs::perms::owner_all);
  const auto write_unit = [&](const std::string& name, std::string text) {
    for (std::size_t at; (at = text.find("/usr/bin/coweld-fw")) != std::string::npos;) {
      text.replace(at, 18, stub.string());
    }
    std::ofstream(dir.path() / name) << text;
    return dir.path() / name;
  };
  const ShellRun ok = sh("SYSTEMD_LOG_COLOR=0 systemd-analyze verify --man=no " + q(write_unit("coweld-fw.service", unit)));
  EXPECT_EQ(ok.exit_code, 0) << ok.out;
  EXPECT_EQ(ok.out, "") << "systemd-analyze has remarks:\n" << ok.out;
  // The check can fail: a misspelt key and a bad CPU list are reported.
  std::string broken = unit;
  broken.replace(broken.find("CPUAffinity=0"), 13, "CPUAfinity=0\nCPUAffinity=zero");
  const ShellRun bad = sh("SYSTEMD_LOG_COLOR=0 systemd-analyze verify --man=no " + q(write_unit("broken.service", broken)));
  EXPECT_TRUE(has(bad.out, "CPUAfinity")) << bad.out;
  EXPECT_TRUE(has(bad.out, "zero")) << bad.out;
}

}  // namespace

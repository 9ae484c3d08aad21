// The collision check of a whole job (host/map/job_check.hpp) on the paper cell's plan, and the
// bounded (incremental) check against the exact per-sample one.
#include "support/paper_job.hpp"
#include "host/map/job_check.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/plan/planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <iostream>
#include <memory>

namespace coweld {
namespace {

class PaperJob : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cell_ = &test::paper_cell();
    job_ = &test::paper_job();
    map_ = std::make_unique<CellMap>(CellMap::from_cell(*cell_));
  }
  static void TearDownTestSuite() { map_.reset(); }
  // Loaded and planned at the first test's set-up, not at start-up (listing the tests is quick).
  static inline const CellModel* cell_ = nullptr;
  static inline const Job* job_ = nullptr;
  static std::unique_ptr<CellMap> map_;
};
std::unique_ptr<CellMap> PaperJob::map_;

TEST_F(PaperJob, EveryReportedCollisionIsReal) {
  // The paper plan as the planner makes it collides in the capsule model (see the issue #7
  // report: the transfer robots' forearms cross while welding, robot1's wrist passes robot3's
  // shoulder on the approach). Whatever the verdict, it must hold up: the first collision and
  // the deepest sample of every capsule-pair span are re-measured here independently.
  const JobCheckReport rep = check_job(*job_, *cell_, *map_, 5);
  for (std::size_t i = 0; i < kPairClasses; ++i) {
    std::cout << to_string(static_cast<PairClass>(i)) << ": " << describe(rep.minimum[i]) << "\n";
  }
  for (const auto& sp : rep.spans) std::cout << "  " << describe(sp) << "\n";
  std::cout << rep.checked << " samples in " << rep.seconds << " s\n";
  EXPECT_EQ(rep.samples, job_->samples.size());
  EXPECT_EQ(rep.checked, (job_->samples.size() - 1) / 5 + 1 + ((job_->samples.size() - 1) % 5 != 0));
  for (const auto& m : rep.minimum) EXPECT_TRUE(m.found);
  const CellChecker checker(*cell_, *map_, cell_->collision, check_robots(*job_, *cell_));
  if (!rep.collision()) {
    EXPECT_EQ(rep.colliding, 0u);
    EXPECT_TRUE(rep.spans.empty());
    return;
  }
  EXPECT_GT(rep.colliding, 0u);
  EXPECT_EQ(rep.spans.front().first_sample, rep.first_collision->sample);
  std::vector<Joints> q(job_->robots.size());
  for (const auto& sp : rep.spans) {
    const auto& smp = job_->samples[sp.deepest_sample];
    for (std::size_t r = 0; r < q.size(); ++r) q[r] = smp.robots[r].q;
    const SampleClearance exact = checker.check(q, to_pose(smp.object.pose));
    EXPECT_TRUE(exact.closest[static_cast<std::size_t>(sp.pair_class)].collision) << describe(sp);
    if (sp.depth <= 0.0) continue;  // an FCL pair (map, pipes): no depth to compare
    // The pair's capsules by label, their overlap by a sampled point-segment distance.
    std::vector<PosedCapsule> all;
    for (std::size_t r = 0; r < q.size(); ++r) {
      const auto s = checker.shapes(r, q[r]);
      all.insert(all.end(), s.begin(), s.end());
    }
    const auto find = [&](const std::string& l) {
      return *std::find_if(all.begin(), all.end(), [&](const PosedCapsule& c) { return c.label() == l; });
    };
    const PosedCapsule a = find(sp.first), b = find(sp.second);
    double d = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 4000; ++i) {
      const Vec3 p = a.p0 + (a.p1 - a.p0) * (i / 4000.0);
      const Vec3 u = b.p1 - b.p0;
      const double t = u.squaredNorm() > 0 ? std::clamp((p - b.p0).dot(u) / u.squaredNorm(), 0.0, 1.0) : 0.0;
      d = std::min(d, (b.p0 + t * u - p).norm());
    }
    EXPECT_NEAR(a.radius + b.radius - d, sp.depth, 2e-4) << describe(sp);
  }
}

TEST_F(PaperJob, BoundedMinimaEqualTheExactOnes) {
  // Exact clearances at every 40th sample, against the incremental job check at the same ones.
  const CellChecker checker(*cell_, *map_, cell_->collision, check_robots(*job_, *cell_));
  const std::size_t every = 40;
  const JobCheckReport rep = check_job(*job_, checker, every);
  std::array<double, kPairClasses> exact;
  exact.fill(std::numeric_limits<double>::infinity());
  std::vector<Joints> q(job_->robots.size());
  for (std::size_t k = 0; k < job_->samples.size(); k = (k + every < job_->samples.size() || k + 1 == job_->samples.size()) ? k + every : job_->samples.size() - 1) {
    const auto& s = job_->samples[k];
    for (std::size_t r = 0; r < q.size(); ++r) q[r] = s.robots[r].q;
    const SampleClearance c = checker.check(q, to_pose(s.object.pose));
    for (std::size_t i = 0; i < kPairClasses; ++i) exact[i] = std::min(exact[i], c.closest[i].distance);
  }
  for (std::size_t i = 0; i < kPairClasses; ++i) {
    // CheckMemory's tolerance: 0.1 mm.
    EXPECT_NEAR(rep.minimum[i].clearance.distance, exact[i], 1e-4) << to_string(static_cast<PairClass>(i));
  }
}

TEST_F(PaperJob, MemoryFindsEveryCollisionOfEverySample) {
  // The first 1500 samples (the approach with its fast joint moves, the grasp, the start of the
  // weld), every sample: the job check, which skips pairs its memory proves far, against the
  // exact check of each sample on its own. Same colliding samples, same classes, minima within
  // the memory's tolerance.
  Job part = *job_;
  part.samples.resize(std::min<std::size_t>(1500, part.samples.size()));
  const CellChecker checker(*cell_, *map_, cell_->collision, check_robots(part, *cell_));
  const JobCheckReport rep = check_job(part, checker, 1);
  EXPECT_GT(rep.pairs_skipped, rep.pairs_measured);  // the memory did its work
  std::array<double, kPairClasses> exact;
  exact.fill(std::numeric_limits<double>::infinity());
  std::size_t colliding = 0;
  std::vector<Joints> q(part.robots.size());
  for (std::size_t k = 0; k < part.samples.size(); ++k) {
    const auto& s = part.samples[k];
    for (std::size_t r = 0; r < q.size(); ++r) q[r] = s.robots[r].q;
    const SampleClearance c = checker.check(q, to_pose(s.object.pose));
    colliding += c.collision() ? 1 : 0;
    if (k == (rep.first_collision ? rep.first_collision->sample : std::size_t{0}) && rep.first_collision) {
      EXPECT_TRUE(c.collision());
      EXPECT_EQ(c.colliding_class(), rep.first_collision->pair_class);
    }
    for (std::size_t i = 0; i < kPairClasses; ++i) exact[i] = std::min(exact[i], c.closest[i].distance);
  }
  EXPECT_EQ(rep.colliding, colliding);
  for (std::size_t i = 0; i < kPairClasses; ++i) {
    EXPECT_NEAR(rep.minimum[i].clearance.distance, exact[i], 1e-4) << to_string(static_cast<PairClass>(i));
  }
  // Every span's pair collides at each of its samples.
  for (const auto& sp : rep.spans) {
    for (std::size_t k = sp.first_sample; k <= sp.last_sample; k += std::max<std::size_t>(1, (sp.last_sample - sp.first_sample) / 7)) {
      const auto& s = part.samples[k];
      for (std::size_t r = 0; r < q.size(); ++r) q[r] = s.robots[r].q;
      EXPECT_TRUE(checker.check(q, to_pose(s.object.pose)).closest[static_cast<std::size_t>(sp.pair_class)].collision)
          << describe(sp) << " at " << k;
    }
  }
}

TEST_F(PaperJob, JobThatDoesNotFitTheCellIsRejected) {
  Job other = *job_;
  other.robots[1].name = "robot9";
  EXPECT_THROW(check_robots(other, *cell_), std::runtime_error);
  other = *job_;
  other.robots[2].model = "er16-1600";
  try {
    (void)check_robots(other, *cell_);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("robot3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(check_job(*job_, *cell_, *map_, 0), std::runtime_error);
}

}  // namespace
}  // namespace coweld

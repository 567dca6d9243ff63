// SqliteStore's particle snapshots (schema version 5): compressed, replaced by a resumed
// run's repeats, listed without their arrays, capped per job.
#include <gtest/gtest.h>

#include <filesystem>

#include "server/store/sqlite_store.h"

namespace triax::server {
namespace {

class SnapshotStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "/snapshot_store_test.db";
    std::filesystem::remove(path_);
    Reopen();
  }
  void Reopen() {
    store_.reset();
    auto s = SqliteStore::Open(path_);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    store_ = std::move(*s);
  }
  void NewJob(const std::string& id) {
    JobRecord r;
    r.id = id;
    r.spec.set_num_clumps(20);
    r.created_unix_ms = 1000;
    ASSERT_TRUE(store_->CreateJob(&r).ok());
  }
  std::string path_;
  std::unique_ptr<SqliteStore> store_;
};

TEST_F(SnapshotStoreTest, SnapshotsAreStoredCompressedReplacedByRepeatsAndCapped) {
  NewJob("a");
  auto snap = [](int64_t seq, int spheres) {
    v1::ParticleSnapshot p;
    p.set_seq(seq);
    p.set_kind(v1::SNAPSHOT_KIND_SHEAR);
    p.set_step(100 * seq);
    p.set_eps_ax(0.01 * seq);
    for (int s = 0; s < spheres; ++s) {
      for (int i = 0; i < 3; ++i) p.add_sphere_xyz_m(0.001f * s + i);
      p.add_sphere_radius_m(0.001f);
      p.add_sphere_clump(s / 4);
    }
    p.add_contact_a(0);
    p.add_contact_b(-3);
    p.add_contact_force_n(1.5f);
    return p;
  };
  ASSERT_TRUE(store_->PutSnapshot("a", snap(5, 400)).ok());
  ASSERT_TRUE(store_->PutSnapshot("a", snap(2, 400)).ok());
  ASSERT_TRUE(store_->PutSnapshot("a", snap(5, 400)).ok());  // a resumed run repeats it
  EXPECT_EQ(store_->PutSnapshot("nope", snap(1, 4)).code(), StatusCode::kNotFound);
  Reopen();
  auto list = store_->ListSnapshots("a");
  ASSERT_TRUE(list.ok()) << list.status().ToString();
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].seq(), 2);
  EXPECT_EQ((*list)[1].seq(), 5);
  EXPECT_EQ((*list)[1].num_spheres(), 400);
  EXPECT_EQ((*list)[1].num_contacts(), 1);
  EXPECT_EQ((*list)[1].step(), 500);
  EXPECT_LT((*list)[1].stored_bytes(), static_cast<int64_t>(snap(5, 400).ByteSizeLong()));
  auto got = store_->GetSnapshot("a", 5);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->SerializeAsString(), snap(5, 400).SerializeAsString());
  EXPECT_EQ(store_->GetSnapshot("a", 3).status().code(), StatusCode::kNotFound);
  // The cap: kMaxSnapshotsPerJob per job; a repeat of a stored one still goes in.
  for (int64_t i = 0;
       static_cast<int>(store_->ListSnapshots("a")->size()) < Store::kMaxSnapshotsPerJob; ++i)
    ASSERT_TRUE(store_->PutSnapshot("a", snap(100 + i, 4)).ok());
  EXPECT_EQ(store_->PutSnapshot("a", snap(99999, 4)).code(), StatusCode::kResourceExhausted);
  EXPECT_TRUE(store_->PutSnapshot("a", snap(5, 4)).ok());
  EXPECT_TRUE(store_->ListSnapshots("b").status().code() == StatusCode::kNotFound);
}

}  // namespace
}  // namespace triax::server

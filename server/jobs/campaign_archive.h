// Campaign archives (v1::CampaignArchive, triax.proto): a campaign with every job and its
// samples, carried from one database to another. `triax campaign export ID -o FILE` writes
// one from a running daemon; `triaxd --db DB --import FILE` stores it (the daemon's lock held,
// so no daemon runs on DB meanwhile). What a researcher gets: a study run in parts on several
// machines (or sessions) is analysed as one (`triax analyze ... --campaign A --campaign B`),
// and a campaign's unfinished jobs run where it was imported.
//
// Import rules: ended jobs (COMPLETED, FAILED, CANCELLED) keep their id, state, times, error,
// result and samples; unfinished ones (QUEUED, RUNNING) come in QUEUED with no samples and run
// from the start when a daemon starts on the database (no checkpoint is carried). The campaign
// keeps its id, name, description, request and creation time. Everything is checked before
// anything is stored, and the store takes it in one transaction: a bad archive, or one whose
// campaign or job ids the database already holds, changes nothing.
//
// Thread safety: pure functions over a Store (which serialises itself).
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"
#include "server/jobs/runner_fns.h"
#include "server/store/store.h"
#include "triax/v1/triax.pb.h"

namespace triax::server {

inline constexpr int32_t kCampaignArchiveVersion = 1;

// What an import stored.
struct ImportSummary {
  std::string campaign_id;
  std::string campaign_name;
  int32_t completed = 0, failed = 0, cancelled = 0;
  int32_t queued = 0;  // unfinished when exported: they run here
  int64_t samples = 0;
};

// Reads an archive file's text (protobuf JSON). InvalidArgument naming the field.
Result<v1::CampaignArchive> ParseCampaignArchive(const std::string& json);

// Checks `a` and stores it (Store::ImportCampaign). An archive is input from anywhere: every
// field that is stored is checked as the daemon would have made it. The campaign: id, name
// (<= 200 bytes), description (<= 256 KiB), request (<= 4 MiB, finite, name <= 200),
// state, creation time. Each job: id, campaign, state, times (>= 0, not in the future,
// finished after started). A job that will run (QUEUED, RUNNING) takes SubmitJob's whole
// validation with `bounds` (this daemon's --threads-per-job and --max-clumps:
// ResolveJobSpec) and is stored resolved; an ended one its spec's validation (ranges, name,
// priority), failure_reason a known one, error <= 16 KiB, a COMPLETED one's result every
// number finite and counts >= 0, every sample gap-free, finite, of a known phase, with
// counts and times >= 0. InvalidArgument naming the bad fields ("jobs[3].samples[7].seq: 9,
// expected 7"), AlreadyExists for ids already stored; in both cases nothing is stored.
Result<ImportSummary> ImportCampaignArchive(Store* store, const RunnerFns& runner,
                                            const v1::CampaignArchive& a,
                                            const JobBounds& bounds = {});

}  // namespace triax::server

// The study's analyses of a campaign (SPEC §5, §6; the paper's figures 3 to 8 and Table 2)
// as pure functions from the campaign's stored jobs to one generic v1::AnalysisReport
// (proto/triax/v1/analysis.proto): named tables, line fits, chart descriptions and notes.
// No store, no gRPC: server/jobs/analysis_service.h fetches the jobs, the CLI prints and
// plots the report. docs/analyses.md describes every table column.
//
// Choices the study leaves open (each one stated again in the report's notes):
//  - Critical values are the runner's (JobResult *_crit): means over the samples with
//    eps_ax in [critical_strain_min, critical_strain_max] (default [0.6, 0.8]).
//  - Only COMPLETED jobs enter compaction, csl, rattlers, rve and speed-accuracy; the others
//    are left out with a note naming them and their state. Stability takes COMPLETED and
//    FAILED jobs (a failure is its data: the reason and the message); cancelled, queued
//    and running ones are left out with a note.
//  - Eq. 4 (RmsError): both shear curves are interpolated linearly on the grid
//    eps_k = k * grid_step, 0 <= eps_k <= min(grid_eps_max, both curves' last eps_ax).
//    grid_step defaults to the reference's sampling interval, grid_eps_max to its stop
//    strain.
//  - rve compares jobs only within a group: every spec field equal but num_clumps and seed
//    (and name, priority, campaign_id, numerics.threads); each group's reference is its
//    completed job of largest N (the first one if several); reference_job_id replaces the
//    reference of its own group only. The speed-accuracy reference is the campaign's first
//    job (a one-at-a-time campaign's base, which is what the speed-accuracy preset builds).
//    AnalyzeRequest.reference_job_id overrides either; it must be a completed job of the
//    campaign.
//  - Speed-accuracy errors: q_crit relative [%], e_crit absolute, and the Eq. 4 RMS of the
//    q and eps_V curves; cost is the job's wall time (machine and load dependent). The
//    Pareto front is computed for each error separately (analysis::ParetoFront).
//  - A job's knob is what differs from the reference among I_n, the time-step factor, N
//    and the skin factor: "reference", one knob name, "a+b" for several, "none" for a
//    repeat of the reference; "other" is added when anything else differs too (P_c, seed,
//    ...; threads and the name excepted).
//  - phi_comp of a completed job is JobResult.compaction_friction_deg (the friction at the
//    end of compaction: the spec's in fixed-friction mode, the lowered one in e_0 mode).
//  - e_n of a stability job is the mean of the particle-particle restitution range (the
//    stability preset sets min = max).
//  - Units: SI inside; tables show stresses in kPa, which each column's unit says.
//
// Thread safety: pure functions.
#pragma once

#include <vector>

#include "core/status.h"
#include "triax/v1/analysis.pb.h"
#include "triax/v1/triax.pb.h"

namespace triax::analysis {

// A job of a campaign as the analyses see it.
struct StudyJob {
  v1::Job job;
  // Its PHASE_SHEAR samples in seq order; filled only for the analyses that need curves
  // (NeedsCurves) and for COMPLETED jobs. Other phases may be present and are skipped.
  std::vector<v1::Sample> samples;
};

// Whether `kind` reads the shear curves (rattlers, rve, speed-accuracy).
bool NeedsCurves(v1::AnalysisKind kind);

// The request alone: kind known and not UNSPECIFIED, campaign_id set, options in range.
// InvalidArgument naming the field, e.g. "grid_step: -1 is negative".
Status ValidateAnalyzeRequest(const v1::AnalyzeRequest& req);

// Runs the analysis of req.kind over `jobs` (the campaign's jobs in submission order).
// Returns InvalidArgument as ValidateAnalyzeRequest, or for a reference_job_id that is not
// among `jobs`; FailedPrecondition when rve/speed-accuracy has no completed reference (the
// given one not COMPLETED, or none at all). An analysis with no usable job returns an
// empty-rowed report with a note, not an error (a campaign may still be running).
Result<v1::AnalysisReport> Analyze(const v1::AnalyzeRequest& req,
                                   const std::vector<StudyJob>& jobs);

// "compaction", "csl", "rattlers", "rve", "speed-accuracy", "stability" (the CLI's names);
// ParseAnalysisKind returns UNSPECIFIED for anything else.
const char* AnalysisKindName(v1::AnalysisKind kind);
v1::AnalysisKind ParseAnalysisKind(const std::string& name);

// The study's Table 2 (P_c [Pa], e_0 min, e_0 max), for the compaction analysis.
struct Table2Row {
  double confining_pressure_pa;
  double e0_min;
  double e0_max;
};
const std::vector<Table2Row>& StudyTable2();

}  // namespace triax::analysis

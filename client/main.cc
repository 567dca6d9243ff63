// triax: the command-line client. `lab` commands run the engine in-process (no daemon);
// the others talk to a triaxd (--server, default the local daemon).
// CLI11 is confined to this file (it is the most expensive header to compile).
#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "client/analyze.h"
#include "client/lab.h"
#include "client/remote.h"
#include "client/run_local.h"
#include "triaxial/spec_fields.h"

namespace {

// One option per settable JobSpec field (spec_fields.h: --shear-inertial-number, with the
// aliases such as --inertial-number), the same in every command that takes a spec.
void AddSpecFlags(CLI::App* cmd, std::vector<std::pair<std::string, std::string>>* out) {
  for (const auto& f : triax::protocol::SpecFields()) {
    std::string names = "--" + f.flag;
    for (const auto& a : f.aliases) names += ",--" + a;
    cmd->add_option_function<std::string>(
           names, [out, path = f.path](const std::string& v) { out->emplace_back(path, v); },
           f.help)
        ->group("Job spec fields");
  }
}

// A pressure option: a number in Pa or with a unit (100kPa, 0.4MPa, 1e5Pa).
CLI::Option* AddPressure(CLI::App* cmd, const std::string& name, double* out,
                         const std::string& help) {
  return cmd->add_option_function<std::string>(
      name,
      [out, name](const std::string& v) {
        auto p = triax::protocol::ParsePressure(v, name);
        if (!p.ok()) throw CLI::ValidationError(p.status().message());
        *out = *p;
      },
      help + " [Pa; or 100kPa, 0.4MPa]");
}

// A usage error: the message, "did you mean" for an unknown flag or command, exit 2.
int UsageError(CLI::App& app, const CLI::ParseError& e, int argc, char** argv) {
  std::string msg = e.what();
  std::string hint;
  if (msg.find("subcommand is required") != std::string::npos) {
    // An unknown command word is not reported by CLI11: suggest the closest command.
    CLI::App* cur = &app;
    for (int i = 1; i < argc && argv[i][0] != '-'; ++i) {
      CLI::App* next = nullptr;
      for (CLI::App* sub : cur->get_subcommands({}))
        if (sub->get_name() == argv[i]) next = sub;
      if (next) {
        cur = next;
        continue;
      }
      std::vector<std::string> names;
      for (const CLI::App* sub : cur->get_subcommands({})) names.push_back(sub->get_name());
      const auto close = triax::protocol::Closest(argv[i], names);
      hint += "\n  " + std::string(argv[i]) + ": not a command";
      for (size_t k = 0; k < close.size(); ++k) hint += (k ? ", " : "; did you mean ") + close[k];
      if (!close.empty()) hint += "?";
      break;
    }
  }
  if (dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr) {
    CLI::App* cur = &app;  // the deepest command that was parsed
    for (bool deeper = true; deeper;) {
      deeper = false;
      for (CLI::App* sub : cur->get_subcommands()) {
        cur = sub;
        deeper = true;
        break;
      }
    }
    std::vector<std::string> names;
    for (CLI::App* a = cur; a; a = a->get_parent()) {
      for (const CLI::Option* opt : a->get_options())
        for (const auto& l : opt->get_lnames()) names.push_back("--" + l);
      for (const CLI::App* sub : a->get_subcommands({})) names.push_back(sub->get_name());
    }
    const auto colon = msg.find(": ");
    std::stringstream words(colon == std::string::npos ? "" : msg.substr(colon + 2));
    std::string w;
    while (words >> w) {
      const auto close = triax::protocol::Closest(w.substr(0, w.find('=')), names);
      if (close.empty()) continue;
      hint += "\n  " + w + ": did you mean";
      for (size_t i = 0; i < close.size(); ++i) hint += (i ? ", " : " ") + close[i];
      hint += "?";
    }
  }
  std::cerr << "triax: " << msg << hint << "\nRun with --help for the usage.\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"triax: drained triaxial DEM tests of clumped particles"};
  // A seed (a uint64 spec field) is parsed by spec_fields.h: "-1" is refused, never wrapped.
  app.require_subcommand(1);
  app.fallthrough();  // --server, --token, --ca-file also after the command
  auto* lab = app.add_subcommand("lab", "calibration and benchmarks, run locally (no daemon)");
  lab->require_subcommand(1);

  triax::client::LabClumpArgs clump_args;
  auto* clump = lab->add_subcommand("clump", "volume, mass and inertia of the tetrahedral clump");
  clump->add_flag("--json", clump_args.json, "print one JSON object");

  triax::client::LabCollideArgs col;
  auto* collide =
      lab->add_subcommand("collide", "head-on collision: measured vs target restitution");
  collide->add_option("--with", col.with, "partner: clump, wall, or sphere (two single spheres)")
      ->check(CLI::IsMember({"clump", "wall", "sphere"}));
  collide->add_option("--en", col.en, "target normal restitution, in (0, 1]");
  collide->add_option("--speed", col.speed_m_s, "relative impact speed [m/s]");
  collide
      ->add_option("--law", col.law,
                   "end of contact: force (Schwager-Poeschel) or overlap (closed form)")
      ->check(CLI::IsMember({"force", "overlap"}));
  collide
      ->add_option("--effective-mass", col.effective_mass,
                   "mass for c_n: clump (whole clumps) or sphere (YADE: member spheres)")
      ->check(CLI::IsMember({"clump", "sphere"}));
  collide->add_option("--dt-factor", col.dt_factor, "time step / critical time step, in (0, 1]");
  collide->add_flag("--json", col.json, "print one JSON object");

  triax::client::LabBenchArgs bench;
  auto* bench_cmd = lab->add_subcommand("bench", "time steps of a dense packing under 100 kPa");
  bench_cmd->add_option("--clumps", bench.clumps, "number of tetrahedral clumps");
  bench_cmd->add_option("--threads", bench.threads, "engine threads");
  bench_cmd->add_option("--steps", bench.steps, "timed steps");
  bench_cmd->add_option("--skin", bench.skin_factor, "neighbour skin / smallest sphere radius");
  bench_cmd
      ->add_option("--near-fraction", bench.near_fraction,
                   "the near list's size as a fraction of the skin, (0, 1]; 1: no near list")
      ->check(CLI::Range(1e-3, 1.0));
  bench_cmd->add_flag("--float-geometry", bench.float_geometry,
                      "the contact geometry in single precision (numerics.contact_precision)");
  bench_cmd->add_flag("--hertz-mindlin", bench.hertz_mindlin,
                      "the contact model Hertz-Mindlin (E 1e8 Pa, nu 0.25, the job defaults) on a "
                      "packing compacted with it (cached apart)");
  AddPressure(bench_cmd, "--pressure", &bench.pressure_pa, "confining pressure of the packing");
  bench_cmd->add_option("--cache-dir", bench.cache_dir, "where packings are cached");
  bench_cmd->add_option("--export", bench.export_path,
                        "write the packing's spheres and box as text");
  bench_cmd->add_option("--export-liggghts", bench.export_liggghts,
                        "write the packing as PREFIX.data (LIGGGHTS read_data) and PREFIX.vars");
  bench_cmd->add_flag("--json", bench.json, "print one JSON object");

  triax::client::RunLocalArgs run_args;
  bool local = false;
  auto* run =
      app.add_subcommand("run", "run one triaxial test in this process (the standalone worker)");
  run->add_flag("--local", local, "run here, without a daemon (required for now)")->required();
  run->add_option("spec", run_args.spec_path, "JobSpec as protobuf JSON (default: all defaults)");
  run->add_option("--out", run_args.out_dir, "folder for samples.csv and result.json");
  run->add_flag("--json", run_args.json, "print result.json's summary on stdout");
  run->add_flag("--quiet", run_args.quiet, "no progress line");
  AddSpecFlags(run, &run_args.sets);
  run->add_option("--snapshots", run_args.snapshots_dir,
                  "write particle snapshots to this folder (.vtp + snapshots.pvd for ParaView)");
  triax::client::RemoteOptions remote;
  if (const char* t = std::getenv("TRIAX_TOKEN")) remote.token = t;
  if (const char* s = std::getenv("TRIAX_SERVER")) remote.server = s;
  app.add_option("--server", remote.server, "daemon address (or $TRIAX_SERVER)")
      ->capture_default_str();
  app.add_option("--token", remote.token, "bearer token (or $TRIAX_TOKEN)");
  app.add_option("--ca-file", remote.ca_file, "PEM root certificates: connect with TLS");

  triax::client::SubmitArgs sub;
  auto* submit =
      app.add_subcommand("submit", "submit a job (JSON spec file and/or flags); prints its id");
  submit->add_option("spec", sub.spec_file,
                     "JobSpec as JSON (protobuf JSON mapping, snake_case keys)");
  AddSpecFlags(submit, &sub.sets);
  submit->add_flag("--watch", sub.watch, "watch the job after submitting it");
  submit->add_flag("--dry-run", sub.dry_run,
                   "print the resolved spec (the defaults filled in, as the daemon would store "
                   "it) and submit nothing");

  triax::client::WatchArgs wa;
  auto* watch = app.add_subcommand(
      "watch", "follow a job live: progress bar, eps_ax, q, eps_V, rattlers, ETA");
  watch->add_option("id", wa.id, "job id")->required();
  watch->add_option("--from-seq", wa.from_seq, "first sample wanted");
  watch->add_flag("--lines", wa.lines, "one line per sample, even on a terminal");

  triax::client::ListArgs la;
  auto* list = app.add_subcommand("list", "list jobs, oldest first");
  list->add_option("--state", la.state,
                   "QUEUED, RUNNING, COMPLETED, FAILED or CANCELLED (any case)");
  list->add_option("--campaign", la.campaign, "campaign id");
  list->add_option("--limit", la.limit, "the N newest jobs only (newest first, as all rows)");
  list->add_flag("--json", la.json, "print a JSON array of jobs");

  triax::client::ShowArgs sa;
  auto* show = app.add_subcommand("show", "show one job (state, error, spec, result)");
  show->add_option("id", sa.id, "job id")->required();
  show->add_flag("--json", sa.json, "print the job as one JSON object");

  std::string cancel_id;
  auto* cancel = app.add_subcommand("cancel", "cancel a queued or running job");
  cancel->add_option("id", cancel_id, "job id")->required();

  triax::client::ExportArgs ea;
  auto* exp = app.add_subcommand("export", "export a job's samples");
  exp->add_option("id", ea.id, "job id")->required();
  exp->add_option("--format", ea.format, "csv, json or vtk (the particle snapshots; -o DIR)")
      ->check(CLI::IsMember({"csv", "json", "vtk"}))
      ->capture_default_str();
  exp->add_option("-o,--output", ea.output, "output file (default stdout); a folder for vtk");

  triax::client::PlotArgs pa;
  auto* plot =
      app.add_subcommand("plot", "plot q, eps_V, e, e_WOR and rattlers against eps_ax (gnuplot)");
  plot->add_option("id", pa.id, "job id")->required();
  plot->add_option("-o,--output", pa.output, "FILE.png or FILE.svg")->required();

  bool info_json = false;
  auto* info = app.add_subcommand("info", "the daemon's version, workers and queue");
  info->add_flag("--json", info_json, "print one JSON object");

  triax::client::CampaignSubmitArgs ca;
  auto* campaign = app.add_subcommand("campaign", "parameter sweeps run by the daemon");
  campaign->require_subcommand(1);
  auto* campaign_submit = campaign->add_subcommand(
      "submit",
      "queue a campaign: a preset (s1, s2, speed-accuracy, stability) or a JSON file "
      "(SubmitCampaignRequest: base, axes, mode)");
  campaign_submit->add_option("preset", ca.preset, "preset name or campaign JSON file")->required();
  campaign_submit->add_option("--scale", ca.scale,
                              "(0, 1]: smaller N, larger I_n, fewer points, for one machine");
  campaign_submit->add_option("--name", ca.name, "campaign name (default: the preset)");
  campaign_submit->add_option("--set", ca.sets,
                              "FIELD=VALUE: override a base field, e.g. shear.stop_strain=0.1 "
                              "(repeatable)");
  campaign_submit->add_option("--axis", ca.axes,
                              "FIELD=V1,V2,...: replace or add a sweep axis (repeatable)");
  campaign_submit->add_option("--mode", ca.mode, "cross (default) or one-at-a-time");
  campaign_submit->add_flag("--watch", ca.watch, "watch the campaign until it ends");
  campaign_submit->add_flag("-q,--quiet", ca.quiet, "do not list the job ids");
  std::string campaign_id;
  bool campaign_json = false;
  auto* campaign_list = campaign->add_subcommand("list", "campaigns with progress and ETA");
  campaign_list->add_flag("--json", campaign_json, "print JSON");
  auto* campaign_show = campaign->add_subcommand("show", "a campaign's progress, ETA and its jobs");
  campaign_show->add_option("id", campaign_id, "campaign id")->required();
  campaign_show->add_flag("--json", campaign_json, "print JSON");
  std::string campaign_output;
  auto* campaign_export = campaign->add_subcommand(
      "export",
      "write a campaign, its jobs and their samples to one file (JSON) for `triaxd --import`");
  campaign_export->add_option("id", campaign_id, "campaign id")->required();
  campaign_export->add_option("-o,--output", campaign_output, "output file (default stdout)");
  auto* campaign_cancel =
      campaign->add_subcommand("cancel", "cancel a campaign's queued and running jobs");
  campaign_cancel->add_option("id", campaign_id, "campaign id")->required();
  auto* campaign_watch =
      campaign->add_subcommand("watch", "follow a campaign: a line per job state change");
  campaign_watch->add_option("id", campaign_id, "campaign id")->required();

  auto* analyze = app.add_subcommand(
      "analyze", "the study's analyses of a campaign, by the daemon: tables, --json, --plot");
  analyze->require_subcommand(1);
  triax::client::AnalyzeArgs an;
  std::vector<CLI::App*> analyses;
  for (const auto& [name, help] : triax::client::AnalysisCommands()) {
    auto* c = analyze->add_subcommand(name, help);
    c->add_option("--campaign", an.campaigns,
                  "campaign id; repeat it to analyse the jobs of several campaigns together")
        ->take_all();
    c->add_option("--job", an.jobs,
                  "job id; repeat it: these jobs, with the campaigns' or alone (any selection)")
        ->take_all();
    c->add_flag("--json", an.json, "print one JSON object instead of tables");
    c->add_option("--plot", an.plot, "also draw the charts to FILE.png or FILE.svg (gnuplot)");
    c->add_option("--size", an.size, "chart size in pixels, WIDTHxHEIGHT");
    if (name == "rve" || name == "speed-accuracy") {
      c->add_option("--reference", an.reference, "reference job id (default: see docs)");
      c->add_option("--grid-step", an.grid_step, "Eq. 4 eps_ax grid step (default: sampling)");
      c->add_option("--grid-eps-max", an.grid_eps_max, "Eq. 4 grid end (default: stop strain)");
    }
    if (name == "csl" || name == "rattlers")
      AddPressure(c, "--split-pressure", &an.split_pressure_pa, "P_c split of the fits");
    if (name == "rattlers")
      c->add_option("--max-curve-points", an.max_curve_points, "curve points per job");
    analyses.push_back(c);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    return UsageError(app, e, argc, argv);
  }
  spdlog::set_level(spdlog::level::warn);
  if (clump->parsed()) return triax::client::RunLabClump(clump_args);
  if (collide->parsed()) return triax::client::RunLabCollide(col);
  if (bench_cmd->parsed()) return triax::client::RunLabBench(bench);
  if (run->parsed()) return triax::client::RunLocal(run_args);
  // Short id prefixes everywhere an id is taken (as git takes a short hash).
  {
    std::vector<std::string*> job_ids, campaign_ids;
    if (watch->parsed()) job_ids.push_back(&wa.id);
    if (show->parsed()) job_ids.push_back(&sa.id);
    if (cancel->parsed()) job_ids.push_back(&cancel_id);
    if (exp->parsed()) job_ids.push_back(&ea.id);
    if (plot->parsed()) job_ids.push_back(&pa.id);
    if (campaign_show->parsed() || campaign_export->parsed() || campaign_cancel->parsed() ||
        campaign_watch->parsed())
      campaign_ids.push_back(&campaign_id);
    for (auto* c : analyses) {
      if (!c->parsed()) continue;
      for (std::string& j : an.jobs) job_ids.push_back(&j);
      if (!an.reference.empty()) job_ids.push_back(&an.reference);
      for (std::string& k : an.campaigns) campaign_ids.push_back(&k);
    }
    if (la.campaign.size() > 0 && list->parsed()) campaign_ids.push_back(&la.campaign);
    for (std::string* id : job_ids)
      if (grpc::Status st = triax::client::ResolveJobId(remote, id); !st.ok())
        return triax::client::PrintError(st);
    for (std::string* id : campaign_ids)
      if (grpc::Status st = triax::client::ResolveCampaignId(remote, id); !st.ok())
        return triax::client::PrintError(st);
  }
  if (submit->parsed()) return triax::client::RunSubmit(remote, sub);
  if (watch->parsed()) return triax::client::RunWatch(remote, wa);
  if (list->parsed()) return triax::client::RunList(remote, la);
  if (show->parsed()) return triax::client::RunShow(remote, sa);
  if (cancel->parsed()) return triax::client::RunCancel(remote, cancel_id);
  if (exp->parsed()) return triax::client::RunExport(remote, ea);
  if (plot->parsed()) return triax::client::RunPlot(remote, pa);
  if (info->parsed()) return triax::client::RunInfo(remote, info_json);
  if (campaign_submit->parsed()) return triax::client::RunCampaignSubmit(remote, ca);
  if (campaign_list->parsed()) return triax::client::RunCampaignList(remote, campaign_json);
  if (campaign_show->parsed())
    return triax::client::RunCampaignShow(remote, campaign_id, campaign_json);
  if (campaign_export->parsed())
    return triax::client::RunCampaignExport(remote, campaign_id, campaign_output);
  if (campaign_cancel->parsed()) return triax::client::RunCampaignCancel(remote, campaign_id);
  if (campaign_watch->parsed()) return triax::client::RunCampaignWatch(remote, campaign_id);
  for (auto* c : analyses) {
    if (!c->parsed()) continue;
    an.kind = c->get_name();
    return triax::client::RunAnalyze(remote, an);
  }
  return 1;
}

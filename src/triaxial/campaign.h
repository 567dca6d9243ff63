// Campaign expansion (SPEC §5): a base job spec and sweep axes -> the list of job specs,
// and the study's presets. Pure functions; the daemon stores and queues what they return.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "core/status.h"
#include "triax/v1/triax.pb.h"
#include "triaxial/spec_fields.h"

namespace triax::protocol {

// One swept parameter. `field` is one of:
//   confining_pressure_pa, num_clumps, seed, compaction.friction_deg, compaction.target_e0,
//   compaction.max_wall_speed_m_s, shear.inertial_number, numerics.time_step_factor,
//   numerics.skin_factor, numerics.contact_precision (by enum number: 1 double, 2 float
//   geometry), sampling.strain_interval, material.restitution (sets both contact types'
//   e_n to one value), servo_gain (compaction and shear); the full list is SweepableFields.
struct SweepAxis {
  std::string field;
  std::vector<double> values;
};

enum class SweepMode {
  kCrossProduct = 0,  // every combination (the study's S1, S2)
  // The base job, then each axis varied alone (speed-accuracy); an axis on "seed" is not a
  // knob but the replicate dimension: every one of those settings is run at each seed.
  kOneAtATime = 1,
};

// Sets one sweepable field (spec_fields.h: SweepableFields, the allow-list; the field's
// flag spelling is accepted too). InvalidArgument naming the field if it is not sweepable,
// or the value if it does not fit the field (a fraction for num_clumps or seed).
Status SetSweepField(v1::JobSpec& spec, const std::string& field, double value);

// The jobs of a campaign, in a fixed order (the last axis varies fastest). Each job is the
// base with its axis values set, then WithDefaults, then ValidateJobSpec: the first invalid
// job fails the whole expansion with InvalidArgument: the spec's own violations, each
// description followed by " (axes[i].values[j] (field = v))", the message that context, ": " and
// the spec's own message; an axis whose field repeats an earlier axis, or a value repeated
// within an axis, is refused too (it would only repeat jobs). ResourceExhausted when more
// than max_jobs would result; nothing partial is returned.
Result<std::vector<v1::JobSpec>> ExpandCampaign(const v1::JobSpec& base,
                                                const std::vector<SweepAxis>& axes,
                                                SweepMode mode = SweepMode::kCrossProduct,
                                                size_t max_jobs = 5000);

struct CampaignPreset {
  std::string name;
  std::string description;  // states N, I_n and the point counts actually used
  v1::JobSpec base;
  std::vector<SweepAxis> axes;
  SweepMode mode = SweepMode::kCrossProduct;
};

// The study's campaigns at scale 1, or scaled down for one machine with 0 < scale < 1:
// N times scale (at least 200), I_n divided by scale (at most 2e-3), point counts times
// scale (at least 3). Presets: "s1" (RVE: N = 500..20000 step 500, P_c = 100 kPa, e_0 0.60),
// "s2" (CSL: N = 7500, 7 P_c x 15 phi_comp from 0.01 to 27 deg), "speed-accuracy" (I_n,
// time-step factor, N and skin around a reference), "stability" (time-step factor x e_n x
// servo gain on a small sample). InvalidArgument for an unknown name or scale.
Result<CampaignPreset> MakePreset(const std::string& name, double scale = 1.0);

}  // namespace triax::protocol

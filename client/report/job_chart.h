// The gnuplot script of `triax plot ID -o FILE.png|.svg`: four panels, q and eps_V against
// eps_ax, e and e_WOR against eps_ax, the rattler fraction against eps_ax (shear samples),
// and q against p over the whole test. Data inline (datablocks); the job's id and name enter
// only as quoted, noenhanced text (client/report/gnuplot.h).
//
// Thread safety: pure function.
#pragma once

#include <string>

#include "core/status.h"
#include "triax/v1/triax.pb.h"

namespace triax::client {

// InvalidArgument naming -o when `output` does not end in .png or .svg.
Result<std::string> JobPlotScript(const v1::Job& job, const v1::GetSamplesResponse& samples,
                                  const std::string& output);

}  // namespace triax::client

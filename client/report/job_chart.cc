#include "client/report/job_chart.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "client/report/gnuplot.h"

namespace triax::client {

Result<std::string> JobPlotScript(const v1::Job& job, const v1::GetSamplesResponse& samples,
                                  const std::string& output) {
  const std::string ext = std::filesystem::path(output).extension().string();
  std::string terminal;
  if (ext == ".png")
    terminal = "pngcairo size 1400,1000 font ',11'";
  else if (ext == ".svg")
    terminal = "svg size 1400,1000 dynamic font ',11'";
  else
    return Status::InvalidArgument(fmt::format("-o: {} must end in .png or .svg", output));
  const int n = std::max(1, job.spec().num_clumps());
  std::ostringstream g;
  g << "set terminal " << terminal << "\n"
    << "set output " << GnuplotQuote(output) << "\n";
  // An undefined e_WOR (unset: every particle a rattler) is written NaN, which gnuplot takes
  // as an undefined point: the curve has a gap there, not a drop to 0.
  int num_shear = 0;
  for (const v1::Sample& s : samples.samples()) num_shear += s.phase() == v1::PHASE_SHEAR;
  // gnuplot refuses a plot of an empty datablock ("x range is invalid"): a panel with nothing
  // to draw yet is an empty frame saying so (a job still compacting, a queued one).
  auto empty_panel = [](const std::string& why) {
    return fmt::format(
        "set label 1 {} at graph 0.5, 0.5 center noenhanced\n"
        "set xrange [0:1]\nset yrange [0:1]\nplot 2 notitle\n"
        "unset label 1\nset autoscale\n",
        GnuplotQuote(why));
  };
  const std::string no_shear =
      samples.samples_size() == 0 ? "no samples yet" : "no shear samples yet";
  g << "$shear << EOD\n";
  for (const v1::Sample& s : samples.samples()) {
    if (s.phase() != v1::PHASE_SHEAR) continue;
    const std::string e_wor = s.has_e_wor() ? fmt::format("{:.10g}", s.e_wor()) : "NaN";
    g << fmt::format("{:.10g} {:.10g} {:.10g} {:.10g} {} {:.10g} {:.10g}\n", s.eps_ax(),
                     s.q_pa() / 1e3, s.eps_v(), s.e(), e_wor, static_cast<double>(s.rattlers()) / n,
                     s.p_pa() / 1e3);
  }
  g << "EOD\n$all << EOD\n";
  for (const v1::Sample& s : samples.samples())
    g << fmt::format("{:.10g} {:.10g}\n", s.p_pa() / 1e3, s.q_pa() / 1e3);
  g << "EOD\n";
  std::string title = job.id();
  if (!job.spec().name().empty()) title += " (" + job.spec().name() + ")";
  title += fmt::format(": N = {}, P_c = {:g} kPa", job.spec().num_clumps(),
                       job.spec().confining_pressure_pa() / 1e3);
  g << "set grid\nset key top left\n"
    << "set multiplot layout 2,2 title " << GnuplotQuote(title) << " noenhanced\n"
    << "set xlabel 'axial strain {/Symbol e}_{ax} [-]'\n"
    << "set ylabel 'deviatoric stress q [kPa]'\n"
    << "set y2label 'volumetric strain {/Symbol e}_V [-]'\n"
    << "set ytics nomirror\nset y2tics\n";
  // eps_ax is never below 0 in shear: its axes start at 0 (not a tick below the data).
  if (num_shear > 0) g << "set xrange [0:*]\n";
  if (num_shear > 0)
    g << "plot $shear using 1:2 with lines lw 2 title 'q', "
         "$shear using 1:3 axes x1y2 with lines lw 2 title '{/Symbol e}_V'\n";
  else
    g << empty_panel(no_shear);
  g << "unset y2label\nunset y2tics\nset ytics mirror\n"
    << "set ylabel 'void ratio [-]'\n";
  if (num_shear > 0)
    g << "plot $shear using 1:4 with lines lw 2 title 'e', "
         "$shear using 1:5 with lines lw 2 title 'e_{WOR}'\n";
  else
    g << empty_panel(no_shear);
  g << "set ylabel 'rattler fraction [-]'\n";
  if (num_shear > 0)
    g << "set yrange [0:*]\nplot $shear using 1:6 with lines lw 2 title 'rattlers / N'\n"
      << "set autoscale\n";
  else
    g << empty_panel(no_shear);
  g << "set xlabel 'mean stress p [kPa]'\nset ylabel 'deviatoric stress q [kPa]'\n";
  if (samples.samples_size() > 0)
    g << "plot $all using 1:2 with lines lw 2 title 'stress path'\n";
  else
    g << empty_panel("no samples yet");
  g << "unset multiplot\nset output\n";
  return g.str();
}

}  // namespace triax::client

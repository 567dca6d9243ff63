// `triax plot ID -o FILE.png|.svg`: four panels with gnuplot (Debian's gnuplot-nox):
// q and eps_V against eps_ax, e and e_WOR against eps_ax, the rattler fraction against
// eps_ax (shear samples), and q against p over the whole test.
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "client/remote.h"

namespace triax::client {

int RunPlot(const RemoteOptions& o, const PlotArgs& a) {
  const std::string ext = std::filesystem::path(a.output).extension().string();
  std::string terminal;
  if (ext == ".png")
    terminal = "pngcairo size 1400,1000 font ',11'";
  else if (ext == ".svg")
    terminal = "svg size 1400,1000 dynamic font ',11'";
  else {
    std::cerr << "triax: -o: " << a.output << " must end in .png or .svg\n";
    return 2;
  }
  auto stub = MakeStub(o);
  v1::Job job;
  v1::GetSamplesResponse samples;
  if (grpc::Status st = FetchJobAndSamples(stub.get(), o, a.id, &job, &samples); !st.ok())
    return PrintError(st);
  const int n = std::max(1, job.spec().num_clumps());
  char dir_tmpl[] = "/tmp/triax-plot-XXXXXX";
  if (!mkdtemp(dir_tmpl)) {
    std::cerr << "triax: cannot make a temporary directory\n";
    return 2;
  }
  const std::filesystem::path dir = dir_tmpl;
  {
    std::ofstream d(dir / "shear.dat");
    d.precision(10);
    d << "# eps_ax q_kpa eps_v e e_wor rattler_fraction p_kpa\n";
    for (const v1::Sample& s : samples.samples()) {
      if (s.phase() != v1::PHASE_SHEAR) continue;
      d << s.eps_ax() << ' ' << s.q_pa() / 1e3 << ' ' << s.eps_v() << ' ' << s.e() << ' '
        << s.e_wor() << ' ' << static_cast<double>(s.rattlers()) / n << ' ' << s.p_pa() / 1e3
        << '\n';
    }
    std::ofstream all(dir / "all.dat");
    all.precision(10);
    for (const v1::Sample& s : samples.samples())
      all << s.p_pa() / 1e3 << ' ' << s.q_pa() / 1e3 << '\n';
  }
  char pc[32];
  std::snprintf(pc, sizeof pc, "%g", job.spec().confining_pressure_pa() / 1e3);
  std::string name = job.spec().name();
  for (char& c : name) {
    if (c == '"' || c == '\\' || c == '_' || c == '^' || c == '{' || c == '}')
      c = ' ';  // no gnuplot markup
  }
  std::string title = job.id();
  if (!name.empty()) title += " (" + name + ")";
  title += ": N = " + std::to_string(job.spec().num_clumps()) + ", P_c = " + pc + " kPa";
  {
    std::ofstream g(dir / "plot.gp");
    g << "set terminal " << terminal << "\n"
      << "set output '" << a.output << "'\n"
      << "set datafile commentschars '#'\n"
      << "set grid\nset key top left\n"
      << "set multiplot layout 2,2 title \"" << title << "\"\n"
      << "set xlabel 'axial strain {/Symbol e}_{ax} [-]'\n"
      << "set ylabel 'deviatoric stress q [kPa]'\nset y2label 'volumetric strain {/Symbol e}_V "
         "[-]'\n"
      << "set ytics nomirror\nset y2tics\n"
      << "plot '" << (dir / "shear.dat").string()
      << "' using 1:2 with lines lw 2 title 'q', '' using 1:3 axes x1y2 with lines lw 2 title "
         "'{/Symbol e}_V'\n"
      << "unset y2label\nunset y2tics\nset ytics mirror\n"
      << "set ylabel 'void ratio [-]'\n"
      << "plot '" << (dir / "shear.dat").string()
      << "' using 1:4 with lines lw 2 title 'e', '' using 1:5 with lines lw 2 title 'e_{WOR}'\n"
      << "set ylabel 'rattler fraction [-]'\n"
      << "plot '" << (dir / "shear.dat").string()
      << "' using 1:6 with lines lw 2 title 'rattlers / N'\n"
      << "set xlabel 'mean stress p [kPa]'\nset ylabel 'deviatoric stress q [kPa]'\n"
      << "plot '" << (dir / "all.dat").string()
      << "' using 1:2 with lines lw 2 title 'stress path'\n"
      << "unset multiplot\n";
  }
  const std::string cmd =
      "gnuplot '" + (dir / "plot.gp").string() + "' 2>'" + (dir / "gnuplot.err").string() + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::ifstream err(dir / "gnuplot.err");
    std::cerr << "triax: gnuplot failed (is gnuplot-nox installed?): " << err.rdbuf() << "\n";
    return 2;
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::printf("%s\n", a.output.c_str());
  return 0;
}

}  // namespace triax::client

// A program built against an installed r2r with nothing but `pkg-config --cflags --libs r2r` (scripts/
// install-test.sh): it links libr2r, round-trips a device through θ = φ(ρ) and back, and loads a first-party
// plugin from the plugin directory pkg-config names (argv[1]); or (argv[2]) the plugin of that id, e.g. one
// built with pkg-config alone. Exit 0 when all of that works.
#include <cmath>
#include <cstdio>

#include "r2r/adapt/plugin_loader.hpp"
#include "r2r/model/device.hpp"
#include "r2r/model/theta.hpp"

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: %s PLUGIN_DIR [ID]\n", argv[0]);
    return 2;
  }
  const r2r::Rho rho = r2r::device_rho(1, 3);
  const r2r::Rho back = r2r::rho_of(r2r::theta_of(rho), rho.z_min, rho.z_max);
  const double rel = std::fabs(back.R - rho.R) / rho.R;
  if (!(rel < 1e-12)) {
    std::fprintf(stderr, "rho -> theta -> rho changed R by %g (relative)\n", rel);
    return 1;
  }
  const r2r::PluginLoad found = r2r::find_strategy(argc == 3 ? argv[2] : "nelder_mead", {argv[1]});
  if (!found.ok()) {
    std::fprintf(stderr, "%s\n", found.error.message.c_str());
    return 1;
  }
  std::printf("libr2r: device (1, 3) R = %.6g Ohm; plugin %s %s from %s\n", rho.R, found.plugin->id.c_str(),
              found.plugin->version.c_str(), found.plugin->file.c_str());
  return 0;
}

// SPDX-License-Identifier: MIT
// The maglev (plants/maglev.hpp) as a plant type: its spec, initial conditions, factory and record.
#include "emulator/plant_adapter.hpp"

#include <array>

#include <fmt/format.h>

#include "emulator/params.hpp"
#include "plants/maglev.hpp"

namespace hil::emulator {
namespace {

using Events = std::vector<PlantModel::ConstraintEvent>;

/// docs/references/rigs.md §3: the ball reaching the magnet face or the stand is a "lost" event
/// (once per arrival); outputs are what the sensor and a current probe see. While held, the ball
/// stays at its initial gap and only the coil current evolves.
struct MaglevSpec {
  using Plant = plants::Maglev;
  using Continuous = Plant::State<double>;
  using Input = Plant::Input<double>;
  static constexpr std::array<std::string_view, 5> kStates{"gap_m", "gap_rate_mps", "current_a",
                                                           "contact", "held_s"};
  static constexpr std::array<std::string_view, 1> kInputs{"coil_v"};
  static constexpr std::array<std::string_view, 3> kOutputs{"gap_m", "current_a", "force_n"};
  static constexpr std::array<std::string_view, 1> kEvents{"lost"};
  using Discrete = std::array<double, 2>;  // contact, held_s

  Plant plant;
  Continuous initial_x;
  double hold_s = 0.0;

  Continuous initial() const { return initial_x; }
  Discrete initial_discrete() const { return {0.0, hold_s}; }
  Continuous derivative(const Continuous& x, const Input& u, const Discrete&) const {
    return plant.derivative(x, u);
  }
  void after_step(Continuous& x, const Continuous& before, Discrete& d, double h) const {
    if (d[1] <= 0.0) return;
    d[1] = std::max(0.0, d[1] - h);
    x(Plant::kGap) = before(Plant::kGap);  // held: only the coil moves
    x(Plant::kGapRate) = 0.0;
  }
  Events constrain(Continuous& x, Discrete& d) const {
    const Plant::Contact c = plant.contact(x);
    const double before = d[0];
    d[0] = static_cast<double>(c);
    if (c == Plant::Contact::kNone || before == static_cast<double>(c)) return {};
    const auto& p = plant.params();
    return {
        {"lost",
         c == Plant::Contact::kMagnet
             ? fmt::format("the ball hit the magnet face (gap {:.1f} mm, coil current {:.3f} A)",
                           p.min_gap_m * 1e3, x(Plant::kCurrent))
             : fmt::format("the ball fell onto the stand (gap {:.1f} mm, coil current {:.3f} A)",
                           p.max_gap_m * 1e3, x(Plant::kCurrent))}};
  }
  std::array<double, 3> measure(const Continuous& x, const Input&, const Discrete&) const {
    return {x(Plant::kGap), x(Plant::kCurrent), plant.force(x(Plant::kGap), x(Plant::kCurrent))};
  }
  std::optional<PlantModel::Jacobians> jacobians() const {
    const plants::Linearization lin = plant.linearize();
    const Continuous e = plant.equilibrium();
    return PlantModel::Jacobians{
        {e(0), e(1), e(2)}, {plant.equilibrium_voltage()}, matrix_rows(lin.A), matrix_rows(lin.B)};
  }
};

/// Where the ball starts (beside the plant's parameters); the defaults are the equilibrium.
struct MaglevSetup {
  double initial_gap_m = 0.0, initial_current_a = 0.0, hold_s = 0.0;
};
constexpr std::array<Param<MaglevSetup>, 3> kMaglevSetup{{
    {"initial_gap_m", &MaglevSetup::initial_gap_m, 1e-5, 1.0, "m",
     "gap at t = 0 (default equilibrium_gap_m; within min_gap_m..max_gap_m)"},
    {"initial_current_a", &MaglevSetup::initial_current_a, 0.0, 1e3, "A",
     "coil current at t = 0 (default equilibrium_current_a)"},
    {"hold_s", &MaglevSetup::hold_s, 0.0, 1e6, "s",
     "the ball is held at its initial gap until then"},
}};
MaglevSetup maglev_setup_defaults(const plants::MaglevParams& p) {
  return {p.equilibrium_gap_m, p.equilibrium_current_a, 0.0};
}

std::unique_ptr<PlantModel> make_maglev(Options& params) {
  plants::MaglevParams p;
  read_params<plants::MaglevParams>(params, plants::kMaglevParams, p);
  p.validate();
  MaglevSetup s = maglev_setup_defaults(p);
  read_params<MaglevSetup>(params, kMaglevSetup, s);
  params.finish();
  if (s.initial_gap_m < p.min_gap_m || s.initial_gap_m > p.max_gap_m)
    params.fail("initial_gap_m", fmt::format("{} is outside min_gap_m..max_gap_m ({}..{})",
                                             s.initial_gap_m, p.min_gap_m, p.max_gap_m));
  const plants::Maglev::State<double> x0(s.initial_gap_m, 0.0, s.initial_current_a);
  return std::make_unique<PlantAdapter<MaglevSpec>>(MaglevSpec{plants::Maglev(p), x0, s.hold_s});
}

}  // namespace

/// The maglev's report plots: the gap, the coil's volts and current.
constexpr std::array<PlotDoc, 3> kMaglevPlots{{
    {"Gap", "mm", 1e3, "x.gap_m"},
    {"Coil volts", "V", 1.0, "u.coil_v"},
    {"Coil current", "A", 1.0, "x.current_a"},
}};

extern constinit const PlantType kMaglevPlant{
    "maglev",
    "magnetic levitation of a steel ball",
    &make_maglev,
    [] {
      const plants::MaglevParams p;
      return join_docs(describe_params<plants::MaglevParams>(plants::kMaglevParams, p),
                       describe_params<MaglevSetup>(kMaglevSetup, maglev_setup_defaults(p)));
    },
    kMaglevPlots,
};

}  // namespace hil::emulator

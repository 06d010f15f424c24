// SPDX-License-Identifier: MIT
// The World's view of a plant: named inputs, outputs and states, one fixed step, its constraint
// events and Jacobians; the linearisation result; and the one record per plant type the factory,
// `hil types` and docs/types.md read (emulator/plant_models.cpp).
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "emulator/params.hpp"
#include "emulator/scenario.hpp"

namespace hil::emulator {

/// A plant behind named signals; owns nothing but parameters (state lives in the World).
class PlantModel {
 public:
  PlantModel() = default;
  virtual ~PlantModel() = default;
  PlantModel(const PlantModel&) = delete;
  PlantModel& operator=(const PlantModel&) = delete;
  [[nodiscard]] virtual std::span<const std::string_view> input_names() const = 0;
  [[nodiscard]] virtual std::span<const std::string_view> output_names() const = 0;
  [[nodiscard]] virtual std::span<const std::string_view> state_names() const = 0;
  [[nodiscard]] virtual std::vector<double> initial_state() const = 0;
  /// One fixed step of length h from x under constant u (the World's integrator policy).
  virtual void step(std::vector<double>& x, const std::vector<double>& u, double h) const = 0;
  virtual void measure(const std::vector<double>& x, const std::vector<double>& u,
                       std::vector<double>& y) const = 0;
  /// A constraint the plant hit during the last step (the robot's body reaching the floor).
  struct ConstraintEvent {
    std::string kind;
    std::string detail;
  };
  /// Every event kind constrain() can report ("fell", "end_stop", "lost").
  [[nodiscard]] virtual std::span<const std::string_view> event_kinds() const = 0;
  /// Applies constraints after a step (may change x); returns what newly happened.
  virtual std::vector<ConstraintEvent> constrain(std::vector<double>& x) const {
    (void)x;
    return {};
  }
  /// The operating point a control engineer linearises at (upright, an equilibrium) and the
  /// exact Jacobians ∂f/∂x, ∂f/∂u there (rows); std::nullopt if the model has none.
  struct Jacobians {
    std::vector<double> x0, u0;
    std::vector<std::vector<double>> A, B;
  };
  [[nodiscard]] virtual std::optional<Jacobians> jacobians() const { return std::nullopt; }
};

/// A plant linearised at its operating point: A, B exact (AutoDiff), C, D of the plant's outputs
/// by central differences of measure(), open-loop eigenvalues.
struct PlantLinearization {
  std::vector<std::string> states, inputs, outputs;
  std::vector<double> x0, u0;
  std::vector<std::vector<double>> A, B, C, D;
  std::vector<std::pair<double, double>> eigenvalues;  ///< (re, im)
};
/// Throws std::invalid_argument if the plant has no linearisation.
PlantLinearization linearize_plant(const PlantModel& plant, const std::string& type);

/// A time plot `hil report` draws by default for a plant type: its title, the unit its values
/// are shown in, the factor from the trace's unit to it, and the trace columns it plots
/// ("x.tilt_rad y.tilt_deg": space-separated; x. states, u. inputs, y. outputs).
struct PlotDoc {
  std::string_view title;
  std::string_view unit;
  double scale = 1.0;
  std::string_view columns;
};

/// One plant type: its name, a summary line, its factory (reads and checks its [plant.params]),
/// its parameter table as documentation rows, and the plots a run report shows of it (none: the
/// report plots every state and every input).
struct PlantType {
  std::string_view name;
  std::string_view summary;
  std::unique_ptr<PlantModel> (*make)(Options& params);
  std::vector<ParamDoc> (*params)();
  std::span<const PlotDoc> plots = {};
};
/// The plant type named `name`; nullptr if there is none.
const PlantType* find_plant_type(std::string_view name);
/// Every plant type, in the order the docs list them.
std::span<const PlantType* const> plant_registry();
/// Builds the plant named by a scenario (the one factory map of plant types).
std::unique_ptr<PlantModel> make_plant(const std::string& type, Options params);

}  // namespace hil::emulator

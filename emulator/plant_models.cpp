// SPDX-License-Identifier: MIT
// The one factory map of plant types (each type's record is defined beside its spec in
// emulator/plant_specs/*.cpp), and the linearisation every plant type shares.
#include <algorithm>
#include <array>
#include <cmath>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>

#include "emulator/plant_adapter.hpp"

namespace hil::emulator {

std::vector<std::vector<double>> matrix_rows(const Eigen::MatrixXd& m) {
  std::vector<std::vector<double>> out(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) out[static_cast<std::size_t>(i)].push_back(m(i, j));
  return out;
}

// Defined beside each spec (emulator/plant_specs/*.cpp).
extern const PlantType kBalanceRobotPlant, kBenchPlant, kDoublePendulumPlant, kMaglevPlant,
    kLinearStateSpacePlant;

namespace {
/// The one factory map of plant types, in the order the docs list them.
constexpr std::array<const PlantType*, 5> kPlantTypes{&kBalanceRobotPlant, &kBenchPlant,
                                                      &kDoublePendulumPlant, &kMaglevPlant,
                                                      &kLinearStateSpacePlant};
}  // namespace

std::span<const PlantType* const> plant_registry() { return kPlantTypes; }

std::span<const std::string_view> plant_types() {
  static const auto kNames = [] {
    std::array<std::string_view, kPlantTypes.size()> names{};
    for (std::size_t i = 0; i < kPlantTypes.size(); ++i) names[i] = kPlantTypes[i]->name;
    return names;
  }();
  return kNames;
}

const PlantType* find_plant_type(std::string_view name) {
  const auto it = std::find_if(kPlantTypes.begin(), kPlantTypes.end(),
                               [&](const PlantType* t) { return t->name == name; });
  return it == kPlantTypes.end() ? nullptr : *it;
}

std::unique_ptr<PlantModel> make_plant(const std::string& type, Options params) {
  const PlantType* plant_type = find_plant_type(type);
  if (plant_type == nullptr)
    throw ScenarioError(fmt::format("{}: unknown plant type \"{}\"", params.where(""), type));
  try {
    return plant_type->make(params);
  } catch (const ScenarioError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    // A Params::validate() that found the parameters non-physical: point at the parameter table.
    throw ScenarioError(fmt::format("{}: plant \"{}\": {}", params.where(""), type, e.what()));
  }
}

PlantLinearization linearize_plant(const PlantModel& plant, const std::string& type) {
  const auto jac = plant.jacobians();
  if (!jac) throw std::invalid_argument(fmt::format("plant \"{}\" has no linearisation", type));
  PlantLinearization out;
  // The Jacobians cover the physical states; bookkeeping states after them (a hold timer) are
  // constants and left out.
  const auto names = plant.state_names();
  for (std::size_t i = 0; i < jac->A.size() && i < names.size(); ++i)
    out.states.emplace_back(names[i]);
  for (auto n : plant.input_names()) out.inputs.emplace_back(n);
  for (auto n : plant.output_names()) out.outputs.emplace_back(n);
  out.x0 = jac->x0;
  out.u0 = jac->u0;
  out.A = jac->A;
  out.B = jac->B;
  // C and D of the outputs by central differences (measure() is smooth at the operating point).
  const std::size_t n = out.states.size(), m = out.inputs.size(), p = out.outputs.size();
  out.C.assign(p, std::vector<double>(n, 0.0));
  out.D.assign(p, std::vector<double>(m, 0.0));
  std::vector<double> yp(p), ym(p);
  auto column = [&](std::vector<double>& v, std::size_t i, std::vector<std::vector<double>>& into) {
    const double h = 1e-6 * std::max(1.0, std::abs(v[i]));
    const double saved = v[i];
    v[i] = saved + h;
    plant.measure(out.x0, out.u0, yp);
    v[i] = saved - h;
    plant.measure(out.x0, out.u0, ym);
    v[i] = saved;
    for (std::size_t r = 0; r < p; ++r) {
      const double d = (yp[r] - ym[r]) / (2.0 * h);
      into[r][i] = std::abs(d) < 1e-9 ? 0.0 : d;  // finite-difference dust is not a coupling
    }
  };
  for (std::size_t i = 0; i < n; ++i) column(out.x0, i, out.C);
  for (std::size_t i = 0; i < m; ++i) column(out.u0, i, out.D);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      A(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = out.A[i][j];
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
  for (const auto& e : ev) out.eigenvalues.emplace_back(e.real(), e.imag());
  return out;
}

}  // namespace hil::emulator

// SPDX-License-Identifier: MIT
// x' = A x + B u, y = C x + D u + y0 as a plant type, every matrix and name from the scenario.
#include "emulator/plant_adapter.hpp"

#include <fmt/format.h>

#include "emulator/params.hpp"

namespace hil::emulator {
namespace {

/// ẋ = A x + B u, y = C x + D u, every matrix and name from the scenario.
class LinearStateSpaceModel final : public PlantModel {
 public:
  struct Config {
    Eigen::MatrixXd A, B, C, D;
    Eigen::VectorXd initial;
    Eigen::VectorXd output_offset;  ///< y0 in y = C x + D u + y0
    std::vector<std::string> states, inputs, outputs;
  };
  explicit LinearStateSpaceModel(Config c) : c_(std::move(c)) {
    for (const auto& n : c_.states) state_views_.emplace_back(n);
    for (const auto& n : c_.inputs) input_views_.emplace_back(n);
    for (const auto& n : c_.outputs) output_views_.emplace_back(n);
  }
  std::span<const std::string_view> input_names() const override { return input_views_; }
  std::span<const std::string_view> output_names() const override { return output_views_; }
  std::span<const std::string_view> state_names() const override { return state_views_; }
  std::span<const std::string_view> event_kinds() const override { return {}; }
  std::vector<double> initial_state() const override {
    return std::vector<double>(c_.initial.data(), c_.initial.data() + c_.initial.size());
  }
  void step(std::vector<double>& x, const std::vector<double>& u, double h) const override {
    const Eigen::VectorXd uu =
        Eigen::Map<const Eigen::VectorXd>(u.data(), static_cast<Eigen::Index>(u.size()));
    Eigen::VectorXd s =
        Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size()));
    rk4_step(s, h,
             [&](const Eigen::VectorXd& v) -> Eigen::VectorXd { return c_.A * v + c_.B * uu; });
    Eigen::Map<Eigen::VectorXd>(x.data(), s.size()) = s;
  }
  void measure(const std::vector<double>& x, const std::vector<double>& u,
               std::vector<double>& y) const override {
    const Eigen::VectorXd yy =
        c_.C * Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size())) +
        c_.D * Eigen::Map<const Eigen::VectorXd>(u.data(), static_cast<Eigen::Index>(u.size())) +
        c_.output_offset;
    y.assign(yy.data(), yy.data() + yy.size());
  }
  std::optional<Jacobians> jacobians() const override {
    return Jacobians{initial_state(), std::vector<double>(c_.inputs.size(), 0.0), matrix_rows(c_.A),
                     matrix_rows(c_.B)};
  }

 private:
  Config c_;
  std::vector<std::string_view> state_views_, input_views_, output_views_;
};

Eigen::MatrixXd read_matrix(Options& o, const std::string& key, Eigen::Index rows,
                            Eigen::Index cols) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(rows, cols);
  const auto flat = o.matrix(key);
  if (static_cast<Eigen::Index>(flat.size()) != rows)
    o.fail(key, fmt::format("expected {} rows, got {}", rows, flat.size()));
  for (Eigen::Index i = 0; i < rows; ++i) {
    if (static_cast<Eigen::Index>(flat[static_cast<std::size_t>(i)].size()) != cols)
      o.fail(key, fmt::format("row {} has {} entries, expected {}", i + 1,
                              flat[static_cast<std::size_t>(i)].size(), cols));
    for (Eigen::Index j = 0; j < cols; ++j)
      m(i, j) = flat[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  }
  return m;
}

std::unique_ptr<PlantModel> make_linear(Options& params) {
  LinearStateSpaceModel::Config c;
  auto names = [&](const char* key) {
    std::vector<std::string> v = params.strings(key);
    if (v.empty()) params.fail(key, "a non-empty array of names is required");
    return v;
  };
  c.states = names("states");
  c.inputs = names("inputs");
  c.outputs = names("outputs");
  const auto n = static_cast<Eigen::Index>(c.states.size()),
             m = static_cast<Eigen::Index>(c.inputs.size()),
             p = static_cast<Eigen::Index>(c.outputs.size());
  c.A = read_matrix(params, "A", n, n);
  c.B = read_matrix(params, "B", n, m);
  c.C = read_matrix(params, "C", p, n);
  c.D = params.has("D") ? read_matrix(params, "D", p, m) : Eigen::MatrixXd::Zero(p, m);
  const auto x0 =
      params.numbers("initial_state", std::vector<double>(static_cast<std::size_t>(n), 0.0),
                     static_cast<std::size_t>(n));
  c.initial = Eigen::Map<const Eigen::VectorXd>(x0.data(), n);
  const auto y0 =
      params.numbers("output_offset", std::vector<double>(static_cast<std::size_t>(p), 0.0),
                     static_cast<std::size_t>(p));
  c.output_offset = Eigen::Map<const Eigen::VectorXd>(y0.data(), p);
  params.finish();
  return std::make_unique<LinearStateSpaceModel>(std::move(c));
}

std::vector<ParamDoc> linear_params() {
  return {
      {"states", "names", "(required)", "", "", "state names"},
      {"inputs", "names", "(required)", "", "", "input names (wire targets)"},
      {"outputs", "names", "(required)", "", "", "output names (wire sources)"},
      {"A", "matrix", "(required)", "", "", "n x n, by rows"},
      {"B", "matrix", "(required)", "", "", "n x m"},
      {"C", "matrix", "(required)", "", "", "p x n"},
      {"D", "matrix", "zeros", "", "", "p x m"},
      {"initial_state", "n numbers", "zeros", "", "", "x at t = 0"},
      {"output_offset", "p numbers", "zeros", "", "", "y0 in y = C x + D u + y0"},
  };
}

}  // namespace

extern constinit const PlantType kLinearStateSpacePlant{
    "linear_state_space",
    "x' = A x + B u, y = C x + D u, all from the scenario",
    &make_linear,
    &linear_params,
};

}  // namespace hil::emulator

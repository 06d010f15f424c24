// SPDX-License-Identifier: MIT
// A scenario's declaration of its controller's linear model ([controller_model], docs/scenarios.md)
// and the linear delay-margin prediction built from it (docs/faults.md "Delay margin"): the
// discrete loop L(z) = C(z) G(z), G the plant linearised at its operating point behind a
// zero-order hold at the controller's sample period, with the static gains of the devices between
// the controller's wired signals and the plant. Only `hil margin delay` and `hil check` read it;
// a run never does.
#pragma once

#include <array>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "emulator/scenario.hpp"

namespace hil::emulator {

/// u = −gain · C(z) · y (negative feedback) between two wired signals, every sample_s.
struct ControllerModel {
  double sample_s = 0.0;
  std::string input;   ///< the wired signal the controller reads ("Dev1.ai0", a device input)
  std::string output;  ///< the wired signal it writes ("Dev1.ao0", a device output)
  double gain = 1.0;
  /// C(z) = Π sections, each (b0 + b1 z^-1 + b2 z^-2)/(a0 + a1 z^-1 + a2 z^-2); a `num`/`den`
  /// declaration is kept as num/den (coefficients of z^0, z^-1, ...).
  std::vector<double> num, den;
  std::vector<std::array<double, 6>> sos;
  std::string where, input_where, output_where;  ///< FILE:LINE:COL of the table and its keys
};

/// Reads [controller_model] (every key checked: lengths, a0 ≠ 0, finite). Throws ScenarioError
/// naming the file, line and key.
ControllerModel read_controller_model(Options& table);
/// The model's input and output must be ends of the scenario's wires (a device input a wire
/// feeds, a device output a wire leaves). Throws ScenarioError naming the key.
void check_controller_model(const Scenario& scenario);
/// "u = -0.25 C(z) y, C = ... (2 ms) Dev1.ai0 -> Dev1.ao0" for `hil check`.
std::string describe_controller_model(const ControllerModel& model);
/// C(z)'s numerator and denominator in z^-1 (sections multiplied out, gain included).
std::pair<std::vector<double>, std::vector<double>> controller_polynomials(
    const ControllerModel& model);

/// A single-input single-output sampled loop: the controller u_k = −C(z) y_k (num/den in z^-1)
/// and the plant's ZOH-sampled path from u to y (its own continuous A, B, C, D: one input column,
/// one output row, the devices' gains folded in). The controller samples y_k, then writes u_k,
/// which holds until the next sample: y_k sees the input held over the previous period.
struct SampledLoop {
  double T = 0.0;
  std::vector<double> num, den;
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  Eigen::RowVectorXd C;
  double D = 0.0;
};

/// One gain crossover of L(e^{jωT}) on (0, π/T) and the delay that brings it onto −1.
struct Crossover {
  double wc_radps = 0.0;
  double phase_margin_deg = 0.0;  ///< phase distance to −1 in the direction a delay moves, [0, 360)
  double margin_s = 0.0;          ///< phase_margin / wc
};

/// The PM/ωc prediction of a sampled loop.
struct LoopPrediction {
  double spectral_radius = 0.0;  ///< of the closed loop without added delay (< 1: stable)
  std::vector<Crossover> crossovers;
  std::optional<Crossover> limiting;  ///< the crossover with the smallest margin
  /// Where the closed-loop eigenvalues of the exact sampled-data loop (a delay on the plant input,
  /// fractional samples included) first reach the unit circle: a check of the PM/ωc figure
  /// (searched up to twice the prediction; left out beyond 500 samples of delay).
  std::optional<double> eigenvalue_margin_s;
};

/// L(e^{jωT}).
std::complex<double> loop_response(const SampledLoop& loop, double w_radps);
/// The largest |eigenvalue| of the closed loop with a transport delay of delay_s on the plant
/// input (exact for a ZOH: the delay splits one period's input between two held samples).
double closed_loop_spectral_radius(const SampledLoop& loop, double delay_s);
/// Every crossover, the limiting one, the closed loop's spectral radius and the eigenvalue check
/// (searched up to max_delay_s).
LoopPrediction predict_loop(const SampledLoop& loop, double max_delay_s = 1.0);

/// The whole prediction for a scenario with a [controller_model].
struct DelayPrediction {
  std::string plant_input, plant_output;  ///< "plant.coil_v", "plant.gap_m"
  /// Controller output → plant input and plant output → controller input, as wired, with the
  /// gains of the devices between at the operating point (finite differences).
  std::string actuator_path, sensor_path;
  double actuator_gain = 0.0, sensor_gain = 0.0;
  double actuator_at = 0.0;  ///< the controller output that holds the plant input at u0
  double sample_s = 0.0;
  LoopPrediction loop;
};
/// Throws std::invalid_argument with the reason if the scenario has no model, the plant no
/// linearisation, or the wiring between the model's signals and the plant is not one chain of
/// static devices.
DelayPrediction predict_delay_margin(const Scenario& scenario, double max_delay_s = 1.0);

}  // namespace hil::emulator

// SPDX-License-Identifier: MIT
// Signal-chain elements between the DAQ board and the plant, as the rigs have them
// (docs/references/rigs.md): the Sabertooth 2x20 in analog mode (double pendulum), the optical gap
// sensor and the coil's power amplifier (maglev). Each is a transfer function of volts; the nodes
// and their scenario records are in signal_chain.cpp.
#pragma once

#include <cstdint>

namespace hil::emulator {

/// The Sabertooth 2x20 analog-mode transfer: clip `in` to 0-5 V, subtract `stop_v`, zero within
/// ±`deadband_v`.
double sabertooth_transfer(double in, double stop_v, double deadband_v);

/// The maglev rig's optical gap sensor (docs/references/rigs.md §3): volts = offset + B (x0 − gap),
/// rising as the gap shrinks, clipped to [min_v, max_v]; optional white noise (rms volts).
struct OpticalSensorOptions {
  double gain_v_per_m = 1140.0;    ///< B = 1.14 V/mm
  double reference_gap_m = 0.008;  ///< x0, where the output reads offset_v
  double offset_v = 5.0;
  double min_v = 0.0, max_v = 10.0;
  double noise_v_rms = 0.0;
  std::uint64_t seed = 1;  ///< of the noise generator
};
double optical_sensor_volts(const OpticalSensorOptions& o, double gap_m);

/// The coil's power amplifier: volts = gain × input, clipped to its supply [min_v, max_v], moving
/// at most slew_v_per_s (0: no limit).
struct CoilAmplifierOptions {
  double gain = 4.0;
  double min_v = 0.0, max_v = 40.0;
  double slew_v_per_s = 0.0;
};
double coil_amplifier_volts(const CoilAmplifierOptions& o, double input_v);

}  // namespace hil::emulator

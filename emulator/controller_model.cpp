// SPDX-License-Identifier: MIT
#include "emulator/controller_model.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "emulator/device_node.hpp"
#include "emulator/plant_model.hpp"

namespace hil::emulator {

// --- [controller_model] ------------------------------------------------------------------------

ControllerModel read_controller_model(Options& o) {
  ControllerModel m;
  m.where = o.where("");
  if (!o.has("sample_s")) o.fail("sample_s", "the controller's sample period is required");
  m.sample_s = o.number("sample_s", 0.0, 1e-6, 1e3);
  for (const char* key : {"input", "output"})
    if (!o.has(key))
      o.fail(key, std::string(key) == "input"
                      ? "the wired signal the controller reads is required (\"Dev1.ai0\")"
                      : "the wired signal the controller writes is required (\"Dev1.ao0\")");
  m.input = o.string("input", "");
  m.output = o.string("output", "");
  m.input_where = o.where("input");
  m.output_where = o.where("output");
  m.gain = o.number("gain", 1.0, -1e12, 1e12);
  if (m.gain == 0.0) o.fail("gain", "a gain of 0 leaves no loop");
  // An empty array is no declaration: a scenario extending one that declares num/den switches
  // to sos with num = [] and den = [] (extends merges tables key by key).
  m.num = o.numbers("num");
  m.den = o.numbers("den");
  const auto rows = o.matrix("sos");
  const bool tf = !m.num.empty() || !m.den.empty();
  if (tf && !rows.empty())
    o.fail("sos",
           "declare C(z) either as num and den or as sos, not both (num = [] and den = [] "
           "clear an inherited num/den)");
  if (!tf && rows.empty())
    o.fail("num",
           "declare C(z) as num and den (coefficients of z^0, z^-1, ...) or as sos "
           "([[b0, b1, b2, a0, a1, a2], ...])");
  if (tf) {
    if (m.num.empty()) o.fail("num", "num and den are declared together");
    if (m.den.empty()) o.fail("den", "num and den are declared together");
    if (m.num.size() > 64) o.fail("num", "expected at most 64 coefficients");
    if (m.den.size() > 64) o.fail("den", "expected at most 64 coefficients");
    if (m.den[0] == 0.0) o.fail("den", "den[0] (the coefficient of z^0) must not be 0");
    if (std::all_of(m.num.begin(), m.num.end(), [](double b) { return b == 0.0; }))
      o.fail("num", "every coefficient is 0: no loop");
  } else {
    if (rows.size() > 32) o.fail("sos", "expected 1 to 32 sections");
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (rows[i].size() != 6)
        o.fail("sos",
               fmt::format("section {} has {} numbers; a section is [b0, b1, b2, a0, a1, a2]", i,
                           rows[i].size()));
      if (rows[i][3] == 0.0) o.fail("sos", fmt::format("section {}: a0 must not be 0", i));
      if (rows[i][0] == 0.0 && rows[i][1] == 0.0 && rows[i][2] == 0.0)
        o.fail("sos", fmt::format("section {}: b0 = b1 = b2 = 0 leaves no loop", i));
      std::array<double, 6> sec{};
      std::copy(rows[i].begin(), rows[i].end(), sec.begin());
      m.sos.push_back(sec);
    }
  }
  o.finish("a [controller_model] has sample_s, input, output, gain and either num and den or sos");
  return m;
}

void check_controller_model(const Scenario& s) {
  const ControllerModel& m = *s.controller_model;
  std::vector<std::string> reads, writes;
  bool input_ok = false, output_ok = false;
  for (const WireSpec& w : s.wires) {
    if (!w.sink.plant) reads.push_back(w.to);
    if (!w.source.plant) writes.push_back(w.from);
    input_ok = input_ok || (!w.sink.plant && w.to == m.input);
    output_ok = output_ok || (!w.source.plant && w.from == m.output);
  }
  if (!input_ok)
    throw ScenarioError(fmt::format(
        "{}: key 'controller_model.input': \"{}\" is not a device input a wire feeds{} (the "
        "controller reads one of: {})",
        m.input_where, m.input, did_you_mean(m.input, reads),
        reads.empty() ? "none" : name_list(reads)));
  if (!output_ok)
    throw ScenarioError(fmt::format(
        "{}: key 'controller_model.output': \"{}\" is not a device output a wire leaves{} (the "
        "controller writes one of: {})",
        m.output_where, m.output, did_you_mean(m.output, writes),
        writes.empty() ? "none" : name_list(writes)));
}

namespace {

/// a · b of polynomials in z^-1.
std::vector<double> multiply(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) out[i + j] += a[i] * b[j];
  return out;
}

std::string coefficients(const std::vector<double>& v) {
  std::string out;
  for (const double x : v) out += fmt::format("{}{:.6g}", out.empty() ? "" : ", ", x);
  return "[" + out + "]";
}

}  // namespace

std::pair<std::vector<double>, std::vector<double>> controller_polynomials(
    const ControllerModel& m) {
  std::vector<double> num = m.num, den = m.den;
  if (!m.sos.empty()) {
    num = {1.0};
    den = {1.0};
    for (const auto& s : m.sos) {
      num = multiply(num, {s[0], s[1], s[2]});
      den = multiply(den, {s[3], s[4], s[5]});
    }
  }
  for (double& b : num) b *= m.gain;
  return {num, den};
}

std::string describe_controller_model(const ControllerModel& m) {
  const std::string c =
      m.sos.empty() ? fmt::format("num {} / den {}", coefficients(m.num), coefficients(m.den))
                    : fmt::format("{} second-order section(s)", m.sos.size());
  return fmt::format("{} = -{}C(z) {} every {} ms; C(z) = {} (in z^-1)", m.output,
                     m.gain == 1.0 ? "" : fmt::format("{} ", m.gain), m.input, m.sample_s * 1e3, c);
}

// --- the sampled loop --------------------------------------------------------------------------

namespace {

/// e^{At} and Γ(t) = ∫_0^t e^{As} ds B, from the exponential of [[A, B], [0, 0]] t.
std::pair<Eigen::MatrixXd, Eigen::VectorXd> zoh(const Eigen::MatrixXd& A, const Eigen::VectorXd& B,
                                                double t) {
  const Eigen::Index n = A.rows();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + 1, n + 1);
  M.topLeftCorner(n, n) = A * t;
  M.topRightCorner(n, 1) = B * t;
  const Eigen::MatrixXd E = M.exp();
  return {E.topLeftCorner(n, n), E.topRightCorner(n, 1)};
}

std::complex<double> polynomial_at(const std::vector<double>& p, std::complex<double> zinv) {
  std::complex<double> v = 0.0, power = 1.0;
  for (const double c : p) {
    v += c * power;
    power *= zinv;
  }
  return v;
}

struct Discrete {
  double T;
  std::vector<double> num, den;
  Eigen::MatrixXd Phi;
  Eigen::VectorXd Gamma;
  Eigen::RowVectorXd C;
  double D;
};

Discrete discretize(const SampledLoop& l) {
  auto [phi, gamma] = zoh(l.A, l.B, l.T);
  return {l.T, l.num, l.den, std::move(phi), std::move(gamma), l.C, l.D};
}

std::complex<double> response(const Discrete& d, double w) {
  const std::complex<double> z = std::polar(1.0, w * d.T), zinv = 1.0 / z;
  const Eigen::Index n = d.Phi.rows();
  const Eigen::MatrixXcd M =
      z * Eigen::MatrixXcd::Identity(n, n) - d.Phi.cast<std::complex<double>>();
  const Eigen::VectorXcd x = M.partialPivLu().solve(d.Gamma.cast<std::complex<double>>());
  const std::complex<double> plant = (d.C.cast<std::complex<double>>() * x)(0) + d.D * zinv;
  return polynomial_at(d.num, zinv) / polynomial_at(d.den, zinv) * plant;
}

}  // namespace

std::complex<double> loop_response(const SampledLoop& loop, double w_radps) {
  return response(discretize(loop), w_radps);
}

double closed_loop_spectral_radius(const SampledLoop& l, double delay_s) {
  // State s_k = [x_k; u_{k-1} .. u_{k-Lu}; y_{k-1} .. y_{k-Ly}]. A delay d = m T + τ puts
  // u_{k-m-1} on the plant over [kT, kT + τ) and u_{k-m} over the rest of the period.
  const double T = l.T;
  auto m = static_cast<Eigen::Index>(std::floor(delay_s / T + 1e-12));
  double tau = delay_s - static_cast<double>(m) * T;
  if (tau < 1e-12 * T) tau = 0.0;
  const Eigen::Index n = l.A.rows();
  const auto na = static_cast<Eigen::Index>(l.den.size()) - 1;
  const auto nb = static_cast<Eigen::Index>(l.num.size()) - 1;
  const Eigen::Index Lu = std::max(na, m + 1), Ly = nb, N = n + Lu + Ly;
  auto unit = [&](Eigen::Index i) {
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(N);
    r(i) = 1.0;
    return r;
  };
  auto u_at = [&](Eigen::Index j) { return unit(n + j - 1); };       // u_{k-j}, j >= 1
  auto y_at = [&](Eigen::Index j) { return unit(n + Lu + j - 1); };  // y_{k-j}, j >= 1
  Eigen::RowVectorXd y = Eigen::RowVectorXd::Zero(N);
  y.head(n) = l.C;
  y += l.D * u_at(m + 1);  // the input held just before the sample
  Eigen::RowVectorXd u = -l.num[0] * y;
  for (Eigen::Index i = 1; i <= nb; ++i) u -= l.num[static_cast<std::size_t>(i)] * y_at(i);
  for (Eigen::Index i = 1; i <= na; ++i) u -= l.den[static_cast<std::size_t>(i)] * u_at(i);
  u /= l.den[0];
  const auto [phi, gamma_late] = zoh(l.A, l.B, T - tau);  // e^{A(T-τ)}, Γ(T-τ)
  const auto [phi_tau, gamma_tau] = zoh(l.A, l.B, tau);
  (void)phi_tau;
  const Eigen::MatrixXd Phi = zoh(l.A, l.B, T).first;
  const Eigen::VectorXd gamma_early = phi * gamma_tau;
  const Eigen::RowVectorXd late = m == 0 ? u : u_at(m), early = u_at(m + 1);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(N, N);
  M.topRows(n) = gamma_late * late + gamma_early * early;
  M.topLeftCorner(n, n) += Phi;
  M.row(n) = u;
  for (Eigen::Index j = 2; j <= Lu; ++j) M.row(n + j - 1) = u_at(j - 1);
  if (Ly > 0) M.row(n + Lu) = y;
  for (Eigen::Index j = 2; j <= Ly; ++j) M.row(n + Lu + j - 1) = y_at(j - 1);
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(M, false).eigenvalues();
  double r = 0.0;
  for (const auto& e : ev) r = std::max(r, std::abs(e));
  return r;
}

LoopPrediction predict_loop(const SampledLoop& loop, double max_delay_s) {
  LoopPrediction p;
  const Discrete d = discretize(loop);
  p.spectral_radius = closed_loop_spectral_radius(loop, 0.0);
  // Crossovers: sign changes of log|L| on a log-spaced grid over (0, π/T), each refined by
  // bisection. The delay turns L by −ωd: the phase distance to −1 that way is (arg L + π) mod 2π.
  const double top = M_PI / loop.T, bottom = top * 1e-7;
  constexpr int kGrid = 8000;
  auto level = [&](double w) { return std::log(std::abs(response(d, w))); };
  double w0 = bottom, f0 = level(w0);
  for (int i = 1; i <= kGrid; ++i) {
    const double w1 = i == kGrid ? top * (1.0 - 1e-9)
                                 : bottom * std::pow(top / bottom, static_cast<double>(i) / kGrid);
    const double f1 = level(w1);
    if (std::isfinite(f0) && std::isfinite(f1) && (f0 > 0.0) != (f1 > 0.0)) {
      double lo = w0, hi = w1, flo = f0;
      for (int k = 0; k < 100 && hi - lo > 1e-13 * hi; ++k) {
        const double mid = 0.5 * (lo + hi), fm = level(mid);
        if ((fm > 0.0) == (flo > 0.0)) {
          lo = mid;
          flo = fm;
        } else {
          hi = mid;
        }
      }
      Crossover c;
      c.wc_radps = 0.5 * (lo + hi);
      double phi = std::fmod(std::arg(response(d, c.wc_radps)) + M_PI, 2.0 * M_PI);
      if (phi < 0.0) phi += 2.0 * M_PI;
      c.phase_margin_deg = phi * 180.0 / M_PI;
      c.margin_s = phi / c.wc_radps;
      p.crossovers.push_back(c);
      if (!p.limiting || c.margin_s < p.limiting->margin_s) p.limiting = c;
    }
    w0 = w1;
    f0 = f1;
  }
  // The check: scan the exact sampled-data loop's eigenvalues with a growing delay (up to twice
  // the prediction) for where they first leave the unit circle, then bisect.
  // Each sample of delay adds a state: beyond kMaxSamples the check is left out (too slow).
  constexpr double kMaxSamples = 500.0;
  const double reach =
      p.limiting ? std::min(max_delay_s, 2.0 * p.limiting->margin_s + 2.0 * loop.T) : 0.0;
  if (p.spectral_radius < 1.0 && p.limiting && reach / loop.T <= kMaxSamples) {
    const double step = std::max(loop.T / 4.0, reach / 80.0);
    double lo = 0.0;
    for (double dl = step; dl <= reach + 1e-15; dl += step) {
      if (closed_loop_spectral_radius(loop, dl) >= 1.0) {
        double hi = dl;
        for (int k = 0; k < 40 && hi - lo > 1e-6 * hi; ++k) {
          const double mid = 0.5 * (lo + hi);
          (closed_loop_spectral_radius(loop, mid) >= 1.0 ? hi : lo) = mid;
        }
        p.eigenvalue_margin_s = 0.5 * (lo + hi);
        break;
      }
      lo = dl;
    }
  }
  return p;
}

// --- from a scenario ---------------------------------------------------------------------------

namespace {

/// One device on the way between the controller and the plant: in at `in`, out at `out`.
struct Hop {
  std::size_t device = 0, in = 0, out = 0;
};

/// The value at the end of `hops` for `v` at their start. Each evaluation builds the devices
/// anew from their configs (a seeded noise source then gives the same sample every time, which
/// cancels in a difference) and lets them settle (a slew limit) before reading.
double through(const Scenario& s, const std::vector<Hop>& hops, double v) {
  for (const Hop& h : hops) {
    const DeviceSpec& spec = s.devices[h.device];
    DaqBoards boards;
    DeviceContext context{spec, nullptr, NullEventSink::instance(), boards};
    const auto node = device_type_of(spec).make(*spec.config, context);
    node->advance(SimTime{0});
    node->set_input(h.in, v);
    node->commit_inputs();
    node->advance(std::chrono::hours(1));
    v = node->output(h.out);
  }
  return v;
}

double slope(const Scenario& s, const std::vector<Hop>& hops, double at) {
  if (hops.empty()) return 1.0;
  const double h = 1e-6 * std::max(std::abs(at), 1e-3);
  return (through(s, hops, at + h) - through(s, hops, at - h)) / (2.0 * h);
}

std::string path_text(const Scenario& s, const std::string& from, const std::vector<Hop>& hops,
                      const std::string& to) {
  std::string out = from;
  for (const Hop& h : hops) out += " -> " + s.devices[h.device].name;
  return out + " -> " + to;
}

const DeviceSpec& chain_device(const Scenario& s, std::size_t node) {
  const DeviceSpec& d = s.devices[node];
  if (d.on_i2c)
    throw std::invalid_argument(fmt::format(
        "device \"{}\" ({}) sits between the controller and the plant: the prediction takes only "
        "static signal-chain elements there",
        d.name, d.type));
  return d;
}

}  // namespace

DelayPrediction predict_delay_margin(const Scenario& s, double max_delay_s) {
  if (!s.controller_model)
    throw std::invalid_argument("the scenario declares no [controller_model]");
  const ControllerModel& model = *s.controller_model;
  DelayPrediction out;
  out.sample_s = model.sample_s;

  // Controller output → plant input: every chain of wires and devices from the model's output.
  std::vector<std::vector<Hop>> chains;
  std::vector<std::size_t> ends;
  {
    struct Frontier {
      WireSpec::End from;
      std::vector<Hop> hops;
    };
    std::vector<Frontier> open;
    std::size_t start = s.devices.size();
    for (const WireSpec& w : s.wires)
      if (!w.source.plant && w.from == model.output) {
        open.push_back({w.source, {}});
        start = w.source.node;
        break;
      }
    while (!open.empty()) {
      const Frontier f = open.back();
      open.pop_back();
      for (const WireSpec& w : s.wires) {
        if (w.source.plant || w.source.node != f.from.node || w.source.port != f.from.port)
          continue;
        if (w.sink.plant) {
          chains.push_back(f.hops);
          ends.push_back(w.sink.port);
          continue;
        }
        const std::size_t node = w.sink.node;
        if (node == start ||
            std::any_of(f.hops.begin(), f.hops.end(),
                        [&](const Hop& h) { return h.device == node; }) ||
            f.hops.size() > s.devices.size())
          continue;
        const DeviceSpec& d = s.devices[node];
        if (d.config->outputs.empty()) continue;
        chain_device(s, node);
        for (std::size_t o = 0; o < d.config->outputs.size(); ++o) {
          Frontier next{{false, node, o}, f.hops};
          next.hops.push_back({node, w.sink.port, o});
          open.push_back(std::move(next));
        }
      }
    }
  }
  if (chains.empty())
    throw std::invalid_argument(fmt::format(
        "no chain of wires and devices leads from the controller's output {} to a plant input",
        model.output));
  if (chains.size() > 1)
    throw std::invalid_argument(fmt::format(
        "the controller's output {} reaches {} plant inputs: the prediction takes one loop",
        model.output, chains.size()));
  const std::vector<Hop> actuator = chains[0];
  const std::size_t input = ends[0];

  // Plant output → controller input: back from the model's input, one wired input per device.
  std::vector<Hop> sensor;
  std::size_t output = 0;
  {
    const WireSpec* w = nullptr;
    for (const WireSpec& x : s.wires)
      if (!x.sink.plant && x.to == model.input) w = &x;
    for (std::size_t guard = 0; w != nullptr && !w->source.plant; ++guard) {
      const std::size_t node = w->source.node;
      const DeviceSpec& d = chain_device(s, node);
      if (guard > s.devices.size())
        throw std::invalid_argument("the wires into the controller's input form a cycle");
      const WireSpec* feed = nullptr;
      std::size_t feeds = 0;
      for (const WireSpec& x : s.wires)
        if (!x.sink.plant && x.sink.node == node) {
          feed = &x;
          ++feeds;
        }
      if (feeds != 1)
        throw std::invalid_argument(fmt::format(
            "device \"{}\" between the plant and the controller's input {} has {} wired inputs: "
            "the prediction follows a chain of one-input devices",
            d.name, model.input, feeds));
      sensor.insert(sensor.begin(), Hop{node, feed->sink.port, w->source.port});
      w = feed;
    }
    if (w == nullptr)
      throw std::invalid_argument(fmt::format(
          "no wire leads from a plant output to the controller's input {}", model.input));
    output = w->source.port;
  }

  const PlantLinearization lin = linearize_plant(*s.plant, s.plant_type);
  out.plant_input = "plant." + lin.inputs.at(input);
  out.plant_output = "plant." + lin.outputs.at(output);

  // The operating point: the plant's output there, and the controller output that holds the
  // plant's input at u0 (bisection on the actuator chain, which may clip elsewhere).
  std::vector<double> y(s.plant->output_names().size());
  s.plant->measure(lin.x0, lin.u0, y);
  const double y0 = y.at(output), u0 = lin.u0.at(input);
  double a0 = u0;
  if (!actuator.empty()) {
    auto miss = [&](double a) { return through(s, actuator, a) - u0; };
    const double m0 = miss(0.0);
    double lo = 0.0, hi = 0.0;
    bool found = m0 == 0.0;
    for (double span = 1e-3; !found && span < 1e9; span *= 2.0)
      for (const double a : {span, -span})
        if (!found && (miss(a) > 0.0) != (m0 > 0.0)) {
          hi = a;
          found = true;
        }
    if (!found)
      throw std::invalid_argument(fmt::format(
          "no controller output {} brings {} to its operating point {} through {}", model.output,
          out.plant_input, u0, path_text(s, model.output, actuator, out.plant_input)));
    for (int k = 0; k < 200 && hi != lo; ++k) {
      const double mid = 0.5 * (lo + hi);
      if (mid == lo || mid == hi) break;
      ((miss(mid) > 0.0) == (m0 > 0.0) ? lo : hi) = mid;
    }
    a0 = 0.5 * (lo + hi);
  }
  out.actuator_at = a0;
  out.actuator_gain = slope(s, actuator, a0);
  out.sensor_gain = slope(s, sensor, y0);
  out.actuator_path = path_text(s, model.output, actuator, out.plant_input);
  out.sensor_path = path_text(s, out.plant_output, sensor, model.input);
  if (out.actuator_gain == 0.0 || out.sensor_gain == 0.0)
    throw std::invalid_argument(
        fmt::format("the {} has no gain at the operating point (saturated): {}",
                    out.actuator_gain == 0.0 ? "actuator chain" : "sensor chain",
                    out.actuator_gain == 0.0 ? out.actuator_path : out.sensor_path));

  SampledLoop loop;
  loop.T = model.sample_s;
  std::tie(loop.num, loop.den) = controller_polynomials(model);
  const auto n = static_cast<Eigen::Index>(lin.A.size());
  loop.A.resize(n, n);
  loop.B.resize(n);
  loop.C.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto r = static_cast<std::size_t>(i);
    for (Eigen::Index j = 0; j < n; ++j) loop.A(i, j) = lin.A[r][static_cast<std::size_t>(j)];
    loop.B(i) = lin.B[r][input] * out.actuator_gain;
    loop.C(i) = lin.C[output][r] * out.sensor_gain;
  }
  loop.D = lin.D[output][input] * out.actuator_gain * out.sensor_gain;
  out.loop = predict_loop(loop, max_delay_s);
  return out;
}

}  // namespace hil::emulator

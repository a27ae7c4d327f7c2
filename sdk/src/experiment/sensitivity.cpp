#include "r2r/experiment/sensitivity.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {

double sensitivity_measure(double theta_j, const double* d, int samples, double f_s) {
  double sum = 0.0;
  for (int k = 0; k < samples; ++k) sum += d[k] * d[k];
  return theta_j * theta_j * sum / f_s;
}

namespace {

// The plant's answer to u(θ̂): y1 = R_g0 + k_g z at the window samples and the first contact time.
struct Response {
  std::vector<double> y1;
  double first_contact = INFINITY;  // s; +∞ when it never touches in the window
};

bool respond(const Config& config, const FlatController& fc, const Rho& device, const Theta& theta_hat,
             Response* out, std::string* why) {
  Profile profile;
  if (Feasibility f = fc.compute(theta_hat, &profile); !f.ok()) {
    *why = f.reason;
    return false;
  }
  SimulatedRelay plant(device, config.timeline, config.pull_in, config.plant);
  Capture capture;
  if (PlantFault fault = actuate(plant, config.actuation, profile, theta_hat(7), 1, &capture); !fault.ok) {
    *why = fault.reason;
    return false;
  }
  const SimTrace& trace = plant.trace();
  out->y1.resize(trace.z.size());
  for (std::size_t k = 0; k < trace.z.size(); ++k) out->y1[k] = device.R_g0 + device.k_g * trace.z[k];
  out->first_contact = trace.impacts.empty() ? INFINITY : trace.impacts.front().t;
  return true;
}

// Raw S_j^y1 of a central difference over the samples t_k < t_end.
double raw_measure(const Config& config, const Response& plus, const Response& minus, double span, double theta_j,
                   double t_end) {
  std::vector<double> d;
  for (std::size_t k = 0; k < plus.y1.size() && config.timeline.t(static_cast<int>(k)) < t_end; ++k)
    // The actual difference of the arguments (θ ± δ rounds), so that the quotient is the derivative it claims.
    d.push_back((plus.y1[k] - minus.y1[k]) / span);
  return sensitivity_measure(theta_j, d.data(), static_cast<int>(d.size()), config.timeline.f_s);
}

void normalise(std::vector<SensitivityRow>& rows, double SensitivityRow::*raw, double SensitivityRow::*norm) {
  double largest = 0.0;
  for (const SensitivityRow& r : rows) largest = std::max(largest, r.*raw);
  for (SensitivityRow& r : rows) r.*norm = largest > 0.0 ? r.*raw / largest : 0.0;
}

// Normalises the check columns by their own largest and returns max |check − main| / main per row.
void check_steps(std::vector<SensitivityRow>& rows, std::vector<double> SensitivityRow::*checks,
                 double SensitivityRow::*norm, double SensitivityRow::*change, double* max_change) {
  const std::size_t n = rows.empty() ? 0 : (rows.front().*checks).size();
  for (std::size_t c = 0; c < n; ++c) {
    double largest = 0.0;
    for (const SensitivityRow& r : rows) largest = std::max(largest, (r.*checks)[c]);
    for (SensitivityRow& r : rows) (r.*checks)[c] = largest > 0.0 ? (r.*checks)[c] / largest : 0.0;
  }
  *max_change = 0.0;
  for (SensitivityRow& r : rows) {
    r.*change = 0.0;
    for (double x : r.*checks)
      if (r.*norm > 0.0) r.*change = std::max(r.*change, std::fabs(x - r.*norm) / r.*norm);
    if (r.*norm >= 1e-3) *max_change = std::max(*max_change, r.*change);
  }
}

}  // namespace

SensitivityTable sensitivity_table(const Config& config) {
  SensitivityTable table;
  Rho device = Rho::nominal();  // the true nominal device, with the config's stops
  const Rho geometry = config.device.resolve();
  device.z_min = geometry.z_min;
  device.z_max = geometry.z_max;
  Theta theta = theta_of(device);
  theta(Theta::kEddy) = config.model.theta10_nominal;  // 0 unless the extended model assumes an eddy loop
  const FlatController fc(config.timeline, config.supply);
  const int n = config.timeline.samples();

  Eigen::MatrixXd dy2;
  if (Feasibility f = fc.sensitivity(theta, &dy2); !f.ok()) {
    table.error = "theta_nom is infeasible: " + f.reason;
    return table;
  }
  std::string why;
  Response nominal;
  if (!respond(config, fc, device, theta, &nominal, &why)) {
    table.error = "theta_nom: " + why;
    return table;
  }
  std::vector<double> steps{kSensitivityStep};
  steps.insert(steps.end(), std::begin(kSensitivityCheckSteps), std::end(kSensitivityCheckSteps));
  for (int j : default_adapted(config.mapping, config.model.eddy)) {
    SensitivityRow row;
    row.j = j;
    row.theta = theta(j);
    // θ_j scales S_j (θ_j² Σ(∂Y/∂θ_j)²/f_s) and the difference steps; θ10, whose nominal value is 0, is scaled
    // by θ10,scale, the unit its search uses (§11).
    const double scale = j == Theta::kEddy ? config.model.theta10_scale : theta(j);
    const Eigen::VectorXd column = dy2.col(j - 1);
    row.raw_y2 = sensitivity_measure(scale, column.data(), n, config.timeline.f_s);
    // Every run first: the free flight ends at the earliest first contact of any of them.
    std::vector<Response> plus(steps.size()), minus(steps.size());
    std::vector<double> span(steps.size());
    row.free_flight_end = nominal.first_contact;
    for (std::size_t s = 0; s < steps.size(); ++s) {
      Theta p = theta, m = theta;
      p(j) += steps[s] * scale;
      m(j) -= steps[s] * scale;
      if (j == Theta::kEddy && m(j) < 0.0) m(j) = theta(j);  // θ10 ≥ 0: a forward difference at θ10 = 0
      span[s] = p(j) - m(j);
      if (!respond(config, fc, device, p, &plus[s], &why) || !respond(config, fc, device, m, &minus[s], &why)) {
        table.error = "theta" + std::to_string(j) + " perturbed by a relative " + std::to_string(steps[s]) + ": " + why;
        return table;
      }
      row.free_flight_end = std::min({row.free_flight_end, plus[s].first_contact, minus[s].first_contact});
    }
    for (std::size_t s = 0; s < steps.size(); ++s) {
      const double whole = raw_measure(config, plus[s], minus[s], span[s], scale, INFINITY);
      const double free = raw_measure(config, plus[s], minus[s], span[s], scale, row.free_flight_end);
      if (s == 0) {
        row.raw_y1 = whole, row.raw_y1_free = free;
      } else {
        row.y1_check.push_back(whole);  // raw here, normalised below
        row.y1_free_check.push_back(free);
      }
    }
    table.rows.push_back(row);
  }
  normalise(table.rows, &SensitivityRow::raw_y2, &SensitivityRow::y2);
  normalise(table.rows, &SensitivityRow::raw_y1, &SensitivityRow::y1);
  normalise(table.rows, &SensitivityRow::raw_y1_free, &SensitivityRow::y1_free);
  check_steps(table.rows, &SensitivityRow::y1_check, &SensitivityRow::y1, &SensitivityRow::y1_step_change,
              &table.max_step_change);
  check_steps(table.rows, &SensitivityRow::y1_free_check, &SensitivityRow::y1_free, &SensitivityRow::y1_free_step_change,
              &table.max_free_step_change);
  return table;
}

}  // namespace r2r

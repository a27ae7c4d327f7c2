#include "r2r/experiment/metrics.hpp"

#include <algorithm>
#include <cmath>

#include "r2r/adapt/cost.hpp"
#include "r2r/control/smoothstep.hpp"

namespace r2r {

double z_reference(const Timeline& tl, double z_min, double z_max, double t) {
  if (t < tl.t_p) return z_max;
  if (t > tl.t_ref()) return z_min;
  return z_max + (z_min - z_max) * smoothstep((t - tl.t_p) / tl.T)[0];
}

double t_near_reference(const Timeline& tl, double z_min, double z_max, double near_gap) {
  // z_ref − z_min = (z_max − z_min)(1 − s) < near_gap  ⇔  s > 1 − near_gap/(z_max − z_min).
  return tl.t_p + tl.T * smoothstep_inverse(1.0 - near_gap / (z_max - z_min));
}

MetricsReference::MetricsReference(const Timeline& tl, double z_min, double z_max, double near_gap)
    : tl_(tl), t_near_ref_(t_near_reference(tl, z_min, z_max, near_gap)) {
  const int n = tl.samples();
  z_ref_.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double zr = z_reference(tl, z_min, z_max, tl.t(k));
    z_ref_[static_cast<std::size_t>(k)] = zr;
    z_ref_sq_ += zr * zr;  // same order as the sum of compute_metrics: the same bits
  }
}

OperationMetrics compute_metrics(const Timeline& tl, const Rho& rho, const ContactOptions& contact,
                                 const Profile& profile, const Capture& capture, const SimTrace& trace) {
  return compute_metrics(MetricsReference(tl, rho.z_min, rho.z_max, contact.near_gap), profile, capture, trace);
}

OperationMetrics compute_metrics(const MetricsReference& ref, const Profile& profile, const Capture& capture,
                                 const SimTrace& trace) {
  const Timeline& tl = ref.timeline();
  OperationMetrics m;
  const auto n = capture.i.size();
  m.J = cost_im(capture.i.data(), profile.y2_hat.data(), n, tl.f_s);
  m.impacts = static_cast<int>(trace.impacts.size());
  for (const Impact& im : trace.impacts) m.v_c = std::isnan(m.v_c) ? im.speed : std::max(m.v_c, im.speed);
  if (!trace.impacts.empty()) m.v_c_first = trace.impacts.front().speed;
  // Take-offs count as bounces only after a contact; the tracking starts armed only after the first one.
  m.bounces = static_cast<int>(trace.take_offs.size());
  // The final contact sequence starts at the first arrival after the last departure beyond the resolution.
  if (trace.closed_at_end) {
    const double last_take_off = trace.take_offs.empty() ? -INFINITY : trace.take_offs.back();
    for (const Impact& im : trace.impacts)
      if (im.t > last_take_off) {
        m.t_c = im.t;
        break;
      }
  }
  m.t_c_error = m.t_c - tl.t_ref();
  m.t_near_error = trace.t_near - ref.t_near_ref();
  const std::vector<double>& z_ref = ref.z_ref();
  const std::size_t samples = std::min(trace.z.size(), z_ref.size());
  double err = 0.0;
  for (std::size_t k = 0; k < samples; ++k) {
    const double e = trace.z[k] - z_ref[k];
    err += e * e;
  }
  m.nrmse_z = std::sqrt(err / ref.z_ref_squared_sum());
  m.closed_in_window = trace.closed_in_window;
  m.failure = !trace.closed_at_end;
  m.clipped_samples = capture.u.empty() ? profile.clipped : capture.clipped;  // flux actuation: the loop's
  m.R_hat = capture.R_hat;
  return m;
}

}  // namespace r2r

#include "cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <array>
#include <cstdio>
#include <cstdlib>

namespace r2r {

using detail::kEventCount;
using detail::State;

struct CvodeIntegrator::Impl {
  SUNContext ctx = nullptr;
  void* mem = nullptr;
  N_Vector y = nullptr;
  N_Vector abstol = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  bool initialised = false;
  int n = 3;                       // states: z, v, λ (+ 4 energy integrals with the ledger)
  std::array<double, 4> energy{};  // the ledger's totals over the operation so far, J
  // What the right-hand side and root functions see during one advance().
  const detail::RelayDynamics* dyn = nullptr;
  Mode mode = Mode::held_open;
  AppliedVoltage u;
  bool armed = false, near = true;
};

namespace {

[[noreturn]] void die(const char* what, int flag) {
  std::fprintf(stderr, "r2r: CVODE %s failed with flag %d\n", what, flag);
  std::abort();
}

void check(int flag, const char* what) {
  if (flag < 0) die(what, flag);
}

int rhs(sunrealtype t, N_Vector yv, N_Vector ydot, void* data) {
  auto* d = static_cast<CvodeIntegrator::Impl*>(data);
  const State y{NV_Ith_S(yv, 0), NV_Ith_S(yv, 1), NV_Ith_S(yv, 2)};
  if (!d->dyn->admissible(y)) return 1;  // recoverable: CVODE retries with a smaller step
  State dy;
  const double u = d->u.at(t);
  d->dyn->rhs(d->mode, y, u, &dy);
  for (int i = 0; i < 3; ++i) NV_Ith_S(ydot, i) = dy[static_cast<std::size_t>(i)];
  if (d->n > 3) {
    // The energy flows of §11.1: i = i_m + λ̇/R_e, i_e = −λ̇/R_e (R_e = R/ε), the magnetic force's power F ż.
    const MagneticCircuit& mc = d->dyn->circuit;
    const double z = d->dyn->gap(d->mode, y[0]);
    const double i = mc.coil_current(z, y[2], u);
    const double lambda_dot = dy[2];
    NV_Ith_S(ydot, 3) = u * i;
    NV_Ith_S(ydot, 4) = mc.p.R * i * i;
    NV_Ith_S(ydot, 5) = mc.epsilon * lambda_dot * lambda_dot / mc.p.R;  // R_e i_e² = λ̇² / R_e
    NV_Ith_S(ydot, 6) = d->mode == Mode::free ? -mc.magnetic_force(z, y[2]) * y[1] : 0.0;
  }
  return 0;
}

int roots(sunrealtype, N_Vector yv, sunrealtype* gout, void* data) {
  auto* d = static_cast<CvodeIntegrator::Impl*>(data);
  const State y{NV_Ith_S(yv, 0), NV_Ith_S(yv, 1), NV_Ith_S(yv, 2)};
  std::array<double, kEventCount> g;
  d->dyn->events(d->mode, y, d->armed, d->near, &g);
  for (int e = 0; e < kEventCount; ++e) gout[e] = g[static_cast<std::size_t>(e)];
  return 0;
}

}  // namespace

CvodeIntegrator::CvodeIntegrator(const Rho& rho, const ContactOptions& contact, const DynamicsOptions& dynamics,
                                 const Timeline& timeline, double rtol, bool energy_ledger)
    : HybridIntegrator(rho, contact, dynamics, timeline), impl_(new Impl) {
  Impl& d = *impl_;
  d.dyn = &dyn_;
  d.n = energy_ledger ? 7 : 3;
  check(SUNContext_Create(nullptr, &d.ctx), "SUNContext_Create");
  d.y = N_VNew_Serial(d.n, d.ctx);
  d.abstol = N_VNew_Serial(d.n, d.ctx);
  // Absolute tolerances scaled to each state's range: 1 mm stroke, ~1 m/s, ~0.02 Wb (energies: ~0.01 J).
  NV_Ith_S(d.abstol, 0) = rtol * 1e-3;
  NV_Ith_S(d.abstol, 1) = rtol * 1.0;
  NV_Ith_S(d.abstol, 2) = rtol * 2e-2;
  for (int i = 3; i < d.n; ++i) NV_Ith_S(d.abstol, i) = rtol * 1e-2;
  for (int i = 0; i < d.n; ++i) NV_Ith_S(d.y, i) = 0.0;
  d.mem = CVodeCreate(CV_BDF, d.ctx);
  if (!d.mem) die("CVodeCreate", -1);
  check(CVodeInit(d.mem, rhs, 0.0, d.y), "CVodeInit");
  check(CVodeSVtolerances(d.mem, rtol, d.abstol), "CVodeSVtolerances");
  check(CVodeSetUserData(d.mem, impl_), "CVodeSetUserData");
  d.A = SUNDenseMatrix(d.n, d.n, d.ctx);
  d.LS = SUNLinSol_Dense(d.y, d.A, d.ctx);
  check(CVodeSetLinearSolver(d.mem, d.LS, d.A), "CVodeSetLinearSolver");
  check(CVodeRootInit(d.mem, kEventCount, roots), "CVodeRootInit");
  int directions[kEventCount];
  for (int& dir : directions) dir = -1;  // every event function counts only when it falls through zero
  check(CVodeSetRootDirection(d.mem, directions), "CVodeSetRootDirection");
  check(CVodeSetMaxNumSteps(d.mem, 1000000), "CVodeSetMaxNumSteps");
  // Leaving a stop starts free motion on the impact surface (g = 0): expected, not worth a warning.
  check(CVodeSetNoInactiveRootWarn(d.mem), "CVodeSetNoInactiveRootWarn");
  // A lift-and-retouch shorter than the internal step would escape the sign test of the root finder.
  check(CVodeSetMaxStep(d.mem, timeline.dt() / 8.0), "CVodeSetMaxStep");
}

CvodeIntegrator::~CvodeIntegrator() {
  Impl& d = *impl_;
  CVodeFree(&d.mem);
  SUNLinSolFree(d.LS);
  SUNMatDestroy(d.A);
  N_VDestroy(d.abstol);
  N_VDestroy(d.y);
  SUNContext_Free(&d.ctx);
  delete impl_;
}

void CvodeIntegrator::on_start() { impl_->energy.fill(0.0); }

void CvodeIntegrator::on_finish(SimTrace* trace) {
  const Impl& d = *impl_;
  if (d.n == 3) return;
  EnergyLedger& e = trace->energy;
  e.valid = true;
  e.input = d.energy[0];
  e.copper = d.energy[1];
  e.eddy = d.energy[2];
  e.mechanical = d.energy[3];
  e.z_end = state()[0];
  e.lambda_end = state()[2];
}

int CvodeIntegrator::advance(Mode mode, const AppliedVoltage& u, double t_end, bool armed, bool near, double* t,
                             State* y) {
  Impl& d = *impl_;
  d.mode = mode;
  d.u = u;
  d.armed = armed;
  d.near = near;
  for (int i = 0; i < 3; ++i) NV_Ith_S(d.y, i) = (*y)[static_cast<std::size_t>(i)];
  for (int i = 3; i < d.n; ++i) NV_Ith_S(d.y, i) = 0.0;  // each piece integrates from 0; totals in d.energy
  check(CVodeReInit(d.mem, *t, d.y), "CVodeReInit");
  check(CVodeSetStopTime(d.mem, t_end), "CVodeSetStopTime");
  sunrealtype t_ret = *t;
  const int flag = CVode(d.mem, t_end, d.y, &t_ret, CV_NORMAL);
  check(flag, "CVode");
  for (int i = 0; i < 3; ++i) (*y)[static_cast<std::size_t>(i)] = NV_Ith_S(d.y, i);
  for (int i = 3; i < d.n; ++i) d.energy[static_cast<std::size_t>(i - 3)] += NV_Ith_S(d.y, i);
  *t = t_ret;
  if (flag != CV_ROOT_RETURN) return -1;
  int found[kEventCount];
  check(CVodeGetRootInfo(d.mem, found), "CVodeGetRootInfo");
  for (int e = 0; e < kEventCount; ++e)
    if (found[e] != 0) return e;
  return -1;
}

}  // namespace r2r

// Compiled closed loop of formation-mj: the passive-force callback of the MuJoCo plants
// and the whole network's controller, stepping MuJoCo without returning to Python.
//
// Every function here is a port of the Python reference implementation named in its
// comment (formation_mj/...), line by line except the sea's and gusts' loads, which compute
// the same sums in chunks the compiler vectorises; tests/test_native.py and the sea tests check
// the two agree to round-off on every feature. Units are those of the Python functions.
//
// Built at first use against the installed MuJoCo's headers (formation_mj/native/__init__.py).

#define _GNU_SOURCE  // sincos: one call for a sine and a cosine of the same angle
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <mujoco/mjdata.h>
#include <mujoco/mjmodel.h>

#include "fleet.h"  // the structs and codes shared with Python

#define FM_MAX_PLANTS 256

// ---------------------------------------------------------------------------------------
// vessel.py: the paper's (f_x, f_y, f_omega) and their Jacobian


static double sgn(double x) { return (x > 0) - (x < 0); }

// |x|^a; pow(|x|, 1) == |x| and pow(|x|, 0) == 1 exactly, so the shortcuts change no bit
static double power(double x, double a) { return a == 1.0 ? fabs(x) : a == 0.0 ? 1.0 : pow(fabs(x), a); }

// vessel._accel
static void body_acceleration(const fm_coeffs* c, int i, const double v[3], double out[3]) {
  const double* m = c->m + 3 * i;
  double damp[3];
  for (int k = 0; k < 3; k++) damp[k] = c->d[3 * i + k] * power(v[k], c->alpha[3 * i + k]) * sgn(v[k]);
  out[0] = m[1] / m[0] * v[1] * v[2] - damp[0] / m[0];
  out[1] = -m[0] / m[1] * v[0] * v[2] - damp[1] / m[1];
  out[2] = (m[0] - m[1]) / m[2] * v[0] * v[1] - damp[2] / m[2];
}

// vessel.body_acceleration_jacobian, row major
static void body_acceleration_jacobian(const fm_coeffs* c, int i, const double v[3], double J[9]) {
  const double* m = c->m + 3 * i;
  double slope[3];
  for (int k = 0; k < 3; k++)
    slope[k] = c->d[3 * i + k] * c->alpha[3 * i + k] * power(v[k], c->alpha[3 * i + k] - 1.0);
  double cc = (m[0] - m[1]) / m[2];
  J[0] = -slope[0] / m[0]; J[1] = m[1] / m[0] * v[2];   J[2] = m[1] / m[0] * v[1];
  J[3] = -m[0] / m[1] * v[2]; J[4] = -slope[1] / m[1]; J[5] = -m[0] / m[1] * v[0];
  J[6] = cc * v[1];           J[7] = cc * v[0];         J[8] = -slope[2] / m[2];
}

// ---------------------------------------------------------------------------------------
// plants/mujoco_plant.py: the passive-force callback


// Written under Python's GIL, read by fm_passive without it (ctypes releases the GIL in
// fm_run): an entry's forces are stored before its data pointer is published, atomically.
static struct {
  const mjData* data;
  const fm_forces* forces;
} registry[FM_MAX_PLANTS];
static mjfGeneric fallback = 0;  // the callback installed before ours, for any other MjData

// disturbances.DisturbanceField.__call__
static void disturbance(const fm_forces* f, double t, double* out /* (n, 3) */) {
  memcpy(out, f->dconst, sizeof(double) * 3 * f->n);
  for (int k = 0; k < f->nterm; k++)
    out[3 * f->tindex[2 * k] + f->tindex[2 * k + 1]] += f->tamp[k] * sin(f->tomega[k] * t + f->tphase[k]);
  for (int k = 0; k < f->npulse; k++) {
    const double* p = f->pulse + 5 * k;
    int slot = 3 * (int)p[0] + (int)p[1];
    if (t < p[3]) continue;
    if (p[4] == 0.0) out[slot] += p[2];
    else if (t < p[3] + p[4]) out[slot] += p[2] * 0.5 * (1.0 - cos(2.0 * M_PI * (t - p[3]) / p[4]));
  }
}

// current.Current.__call__ for one vessel
static void current_at(const fm_forces* f, const double p[2], const double pdot[2], double t,
                       double vc[2], double rate[2]) {
  for (int k = 0; k < 2; k++) {
    vc[k] = f->cv0[k] + (p[0] * f->cg[2 * k] + p[1] * f->cg[2 * k + 1]);
    rate[k] = pdot[0] * f->cg[2 * k] + pdot[1] * f->cg[2 * k + 1];
  }
  if (f->cperiod) {
    double w = 2 * M_PI / f->cperiod;
    for (int k = 0; k < 2; k++) {
      vc[k] = vc[k] + f->camp[k] * sin(w * t);
      rate[k] = rate[k] + f->camp[k] * w * cos(w * t);
    }
  }
}

// ---------------------------------------------------------------------------------------
// environment/: the sea's and the wind's body-frame force on craft i

// Sines and cosines of n angles at once, written without branches so that the compiler
// vectorises the loop (with AVX2 where the CPU has it: GCC's target_clones picks at load time;
// -ffp-contract=off keeps both clones' results bit-identical). Cody and Waite's reduction by
// pi/2 in three 33-bit parts (each q * part is exact for |q| < 2^20) and the minimax kernels of
// fdlibm's k_sin.c and k_cos.c (Sun Microsystems, 1993) on [-pi/4, pi/4]: within 4.5e-16 of
// libm's sincos (tests/test_native_properties.py). Angles beyond FAST_TRIG_LIMIT (or NaN) go to libm.
#define FAST_TRIG_LIMIT 1.0e6
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__GLIBC__)  // ifunc: glibc
#define FM_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define FM_VECTOR_CLONES
#endif
FM_VECTOR_CLONES static void sincos_many(const double* restrict x, double* restrict s, double* restrict c, int n) {
  const double two_over_pi = 6.36619772367581382433e-01, shifter = 6755399441055744.0;  // 1.5 * 2^52
  const double p1 = 1.57079632673412561417e+00, p2 = 6.07710050630396597660e-11, p3 = 2.02226624871116645580e-21;
  const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03, S3 = -1.98412698298579493134e-04,
               S4 = 2.75573137070700676789e-06, S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03, C3 = 2.48015872894767294178e-05,
               C4 = -2.75573143513906633035e-07, C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  int far = 0;
  for (int k = 0; k < n; k++) far |= !(fabs(x[k]) <= FAST_TRIG_LIMIT);  // NaN too
  if (far) {
    for (int k = 0; k < n; k++) sincos(x[k], s + k, c + k);
    return;
  }
  for (int k = 0; k < n; k++) {
    double q = (x[k] * two_over_pi + shifter) - shifter;  // the nearest integer to x / (pi / 2)
    double r = ((x[k] - q * p1) - q * p2) - q * p3, z = r * r;
    double sr = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    double cr = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    int quadrant = (int)q;
    double a = (quadrant & 1) ? cr : sr, b = (quadrant & 1) ? sr : cr;
    s[k] = (quadrant & 2) ? -a : a;
    c[k] = ((quadrant + 1) & 2) ? -b : b;
  }
}

// The sum of a[0..n), four running sums at once (the compiler vectorises it; numpy's own sums
// are pairwise, so neither order is the reference's: they agree to round-off)
static inline __attribute__((always_inline)) double sum_of(const double* a, int n) {
  double lane[4] = {0.0, 0.0, 0.0, 0.0};
  int j = 0;
  for (; j + 4 <= n; j += 4)
    for (int l = 0; l < 4; l++) lane[l] += a[j + l];
  for (int l = 0; j < n; j++, l++) lane[l] += a[j];
  return (lane[0] + lane[1]) + (lane[2] + lane[3]);
}

#define WAVE_CHUNK 64  // components per pass: a chunk's angles go through sincos_many at once
enum { SURGE, SWAY, YAW, AHEAD_X_RE, AHEAD_X_IM, ASTERN_X_RE, ASTERN_X_IM,
       AHEAD_Y_RE, AHEAD_Y_IM, ASTERN_Y_RE, ASTERN_Y_IM, WAVE_TERMS };

// Each component's phase at the hull at (x, y) at time t, the cosine and sine of its direction
// relative to the heading chi = beta - heading, and its strip integrals' argument k L cos(chi) / 2,
// for components [first, first + count) (restrict: the outputs alias nothing, so this vectorises)
static inline __attribute__((always_inline)) void wave_angles(const fm_forces* f, int first, int count, double t, double x, double y, double ch, double sh,
                        double L, double* restrict theta, double* restrict half, double* restrict cchi,
                        double* restrict schi) {
  int nw = f->nwave;
  const double *omega = f->wave + nw + first, *kx = omega + nw, *ky = kx + nw, *wavenumber = ky + nw;
  const double *phase = wavenumber + nw, *cb = f->wbeta + first, *sb = cb + nw;
  for (int j = 0; j < count; j++) {
    double cos_chi = cb[j] * ch + sb[j] * sh;
    theta[j] = omega[j] * t + phase[j] - (x * kx[j] + y * ky[j]);
    cchi[j] = cos_chi, schi[j] = sb[j] * ch - cb[j] * sh, half[j] = 0.5 * wavenumber[j] * cos_chi * L;
  }
}

// wave_loads.WaveLoads.first_order + drift for vessel i at pose (x, y, heading), added to out:
// per component, its phase at the hull and its strip integrals' sinc(k L cos(chi) / 2) and
// derivative; then each term's sum over the components. Branch-free loops (vectorised).
FM_VECTOR_CLONES static void wave_force(const fm_forces* f, int i, double t, double x, double y, double heading, double out[3]) {
  const double* h = f->whull + 7 * i;
  double L = h[0], B = h[1], mx = h[2], my = h[3], dxl = h[4], dyl = h[5], half_l2 = h[6];
  double ch = cos(heading), sh = sin(heading), root_b = sqrt(B), root_l = sqrt(L);
  double theta[WAVE_CHUNK], half[WAVE_CHUNK], cchi[WAVE_CHUNK], schi[WAVE_CHUNK];
  double st[WAVE_CHUNK], ct[WAVE_CHUNK], s_half[WAVE_CHUNK], c_half[WAVE_CHUNK];
  double term[WAVE_TERMS][WAVE_CHUNK], total[WAVE_TERMS] = {0};
  int nw = f->nwave;
  for (int first = 0; first < nw; first += WAVE_CHUNK) {
    int count = nw - first < WAVE_CHUNK ? nw - first : WAVE_CHUNK;
    const double *amplitude = f->wave + first, *omega = amplitude + nw;
    const double *depth_mean = f->wcomp + (long)i * 2 * nw + first, *root_amplitude = depth_mean + nw;
    wave_angles(f, first, count, t, x, y, ch, sh, L, theta, half, cchi, schi);
    sincos_many(theta, st, ct, count);
    sincos_many(half, s_half, c_half, count);
    for (int j = 0; j < count; j++) {
      // sinc(s) and its derivative (wave_loads._sinc, _sinc_derivative): s cos s - sin s over s^2
      double s = half[j], inverse = 1.0 / (s == 0.0 ? 1.0 : s);
      double sv = s == 0.0 ? 1.0 : s_half[j] * inverse;
      double sd_small = -s / 3.0, sd_large = (c_half[j] - sv) * inverse;
      double sd = isless(fabs(s), 1e-4) ? sd_small : sd_large;  // quiet comparisons: no branch
      double w = omega[j], speed = w * amplitude[j] * depth_mean[j], i0 = L * sv, j1 = half_l2 * sd;
      double sway_unit = schi[j] * speed;
      term[SURGE][j] = cchi[j] * i0 * speed * (dxl * ct[j] - mx * w * st[j]);
      term[SWAY][j] = sway_unit * i0 * (dyl * ct[j] - my * w * st[j]);
      term[YAW][j] = sway_unit * j1 * (-my * w * ct[j] - dyl * st[j]);
      // drift: the reflected amplitude of the waves met on each side, ahead (+) and astern (-)
      double wx = root_amplitude[j] * fabs(cchi[j]) * root_b, wy = root_amplitude[j] * fabs(schi[j]) * root_l;
      double ax = isgreater(cchi[j], 0.0) ? wx : 0.0, bx = isless(cchi[j], 0.0) ? wx : 0.0;
      double ay = isgreater(schi[j], 0.0) ? wy : 0.0, by = isless(schi[j], 0.0) ? wy : 0.0;
      term[AHEAD_X_RE][j] = ax * ct[j], term[AHEAD_X_IM][j] = ax * st[j];
      term[ASTERN_X_RE][j] = bx * ct[j], term[ASTERN_X_IM][j] = bx * st[j];
      term[AHEAD_Y_RE][j] = ay * ct[j], term[AHEAD_Y_IM][j] = ay * st[j];
      term[ASTERN_Y_RE][j] = by * ct[j], term[ASTERN_Y_IM][j] = by * st[j];
    }
    for (int q = 0; q < WAVE_TERMS; q++) total[q] += sum_of(term[q], count);
  }
  double* T = total;
  out[0] += T[SURGE] + (T[AHEAD_X_RE] * T[AHEAD_X_RE] + T[AHEAD_X_IM] * T[AHEAD_X_IM]) -
            (T[ASTERN_X_RE] * T[ASTERN_X_RE] + T[ASTERN_X_IM] * T[ASTERN_X_IM]);
  out[1] += T[SWAY] + (T[AHEAD_Y_RE] * T[AHEAD_Y_RE] + T[AHEAD_Y_IM] * T[AHEAD_Y_IM]) -
            (T[ASTERN_Y_RE] * T[ASTERN_Y_RE] + T[ASTERN_Y_IM] * T[ASTERN_Y_IM]);
  out[2] += T[YAW];
}

// wind.WindGusts.speed and wind.blendermann_loads for vessel i, added to out
static void wind_force(const fm_forces* f, int i, double t, double x, double y, double heading, const double v[3],
                       double out[3]) {
  double speed = f->air_speed;
  if (f->ngust) {
    double delay = (x * f->air_dir[0] + y * f->air_dir[1]) / f->air_speed;
    const double *amplitude = f->gust, *omega = amplitude + f->ngust, *phase = omega + f->ngust;
    double angle[WAVE_CHUNK], sn[WAVE_CHUNK], cs[WAVE_CHUNK];
    for (int first = 0; first < f->ngust; first += WAVE_CHUNK) {
      int count = f->ngust - first < WAVE_CHUNK ? f->ngust - first : WAVE_CHUNK;
      for (int j = 0; j < count; j++) angle[j] = (t - delay) * omega[first + j] + phase[first + j];
      sincos_many(angle, sn, cs, count);
      for (int j = 0; j < count; j++) cs[j] *= amplitude[first + j];
      speed += sum_of(cs, count);
    }
  }
  double cd = f->air_dir[0] * cos(heading) + f->air_dir[1] * sin(heading);  // the wind in the body frame
  double sd = f->air_dir[1] * cos(heading) - f->air_dir[0] * sin(heading);
  double u = v[0] - speed * cd, w = v[1] - speed * sd, gamma = atan2(w, u), q = 0.5 * 1.224 * (u * u + w * w);
  const double* a = f->airhull + 8 * i;  // A_F, A_L, L, s_L, CD_t, CD_l head, CD_l stern, delta
  double cdl = fabs(gamma) <= 0.5 * M_PI ? a[5] : a[6], s2 = sin(2.0 * gamma);
  double den = 1.0 - 0.5 * a[7] * (1.0 - cdl * a[0] / (a[4] * a[1])) * s2 * s2;
  double cx = -cdl * cos(gamma) / den, cy = a[4] * sin(gamma) / den;
  double cn = (a[3] / a[2] - 0.18 * (fabs(gamma) - 0.5 * M_PI)) * cy;
  out[0] += q * cx * a[0];
  out[1] -= q * cy * a[1];
  out[2] -= q * cn * a[1] * a[2];
}

// environment.field.EnvironmentField.total for vessels [start, stop): ext (n, 3)
static void environment_range(const fm_forces* f, const mjData* d, int start, int stop, double* ext) {
  for (int i = start; i < stop; i++) {
    const int* qa = f->qadr + 3 * i;
    const int* da = f->dadr + 3 * i;
    double th = d->qpos[qa[2]], c = cos(th), s = sin(th), x = d->qpos[qa[0]], y = d->qpos[qa[1]];
    double qd0 = d->qvel[da[0]], qd1 = d->qvel[da[1]];
    double v[3] = {c * qd0 + s * qd1, -s * qd0 + c * qd1, d->qvel[da[2]]};
    double* out = ext + 3 * i;
    out[0] = out[1] = out[2] = 0.0;
    if (f->nwave) wave_force(f, i, d->time, x, y, th, out);
    if (f->air) wind_force(f, i, d->time, x, y, th, v, out);
  }
}

#define FM_MAX_THREADS 16
#define FM_THREAD_WORK 20000  // vessels x (wave + gust components) from which threads pay for themselves

typedef struct {
  const fm_forces* f;
  const mjData* d;
  int start, stop;
  double* ext;
} environment_job;

static void* environment_worker(void* arg) {
  environment_job* job = (environment_job*)arg;
  environment_range(job->f, job->d, job->start, job->stop, job->ext);
  return 0;
}

// The environment's loads of every vessel, split over f->threads threads for a large fleet
// (each vessel's load is computed alone, so the split changes no bit)
static void environment_forces(const fm_forces* f, const mjData* d, double* ext) {
  int threads = f->threads < FM_MAX_THREADS ? f->threads : FM_MAX_THREADS;
  if (threads > f->n) threads = f->n;
  if (threads < 2 || (long)f->n * (f->nwave + f->ngust) < FM_THREAD_WORK) {
    environment_range(f, d, 0, f->n, ext);
    return;
  }
  pthread_t ids[FM_MAX_THREADS];
  environment_job jobs[FM_MAX_THREADS];
  int started = 0;
  for (int k = 1; k < threads; k++) {
    jobs[k] = (environment_job){f, d, (int)((long)f->n * k / threads), (int)((long)f->n * (k + 1) / threads), ext};
    if (pthread_create(&ids[k], 0, environment_worker, &jobs[k])) break;  // no thread: do the rest here
    started = k;
  }
  environment_range(f, d, 0, (int)((long)f->n / threads), ext);
  if (started + 1 < threads)
    environment_range(f, d, (int)((long)f->n * (started + 1) / threads), f->n, ext);
  for (int k = 1; k <= started; k++) pthread_join(ids[k], 0);
}

// dynamics.maneuvering.ManeuveringModel.acceleration of craft i at relative velocity nu, its
// thrusters' force from the shaft speeds in d->act (dynamics.thrusters.ThrusterSet.body_force)
// plus the environment's force ext
static void craft_acceleration(const fm_forces* f, const mjData* d, int i, const double nu[3], const double ext[3],
                               double out[3]) {
  const double *M = f->cmass + 4 * i, *L = f->clinear + 5 * i, *Q = f->cmodulus + 10 * i, *X = f->ccross + 3 * i;
  double tau[3] = {0.0, 0.0, 0.0};
  for (int j = f->tfirst[i]; j < f->tfirst[i + 1]; j++) {
    double n = d->act[f->tact[j]], T = (n >= 0.0 ? f->tcoef[2 * j] : f->tcoef[2 * j + 1]) * n * fabs(n);
    for (int k = 0; k < 3; k++) tau[k] += T * f->tconfig[3 * j + k];
  }
  for (int k = 0; k < 3; k++) tau[k] += ext[k];
  double u = nu[0], v = nu[1], r = nu[2], au = fabs(u), av = fabs(v), ar = fabs(r);
  double X0 = M[1] * v * r + M[2] * r * r, Y0 = -M[0] * u * r, N0 = (M[0] - M[1]) * u * v - M[2] * u * r;
  double Xd = L[0] * u + (Q[0] * au * u + Q[1] * u * u * u);
  double Yd = (L[1] * v + L[2] * r) + (Q[2] * av * v + Q[3] * ar * v + Q[4] * av * r + Q[5] * ar * r);
  double Nd = (L[3] * v + L[4] * r) + (Q[6] * av * v + Q[7] * ar * v + Q[8] * av * r + Q[9] * ar * r);
  int strips = (int)X[2];
  if (strips > 0) {  // strip theory, midpoint rule
    double dx = X[1] / strips, k = X[0] * dx, Ys = 0.0, Ns = 0.0;
    for (int j = 0; j < strips; j++) {
      double x = (j + 0.5) * dx - 0.5 * X[1], sl = v + x * r, drag = k * fabs(sl) * sl;
      Ys += drag;
      Ns += drag * x;
    }
    Yd += Ys;
    Nd += Ns;
  }
  double Fx = tau[0] + X0 + Xd, Fy = tau[1] + Y0 + Yd, Fn = tau[2] + N0 + Nd;
  double det = M[1] * M[3] - M[2] * M[2];
  out[0] = Fx / M[0];
  out[1] = (M[3] * Fy - M[2] * Fn) / det;
  out[2] = (M[1] * Fn - M[2] * Fy) / det;
}

// body_acceleration of vessel i: the paper's model, or a craft's with the environment's force ext
static void model_acceleration(const fm_forces* f, const mjData* d, int i, const double v[3], const double ext[3],
                               double out[3]) {
  if (f->craft) craft_acceleration(f, d, i, v, ext, out);
  else body_acceleration(&f->plant, i, v, out);
}

// plants.model.fleet_rhs with tau = 0 (or the rotated disturbance for the fluid plant)
static void add_forces(const fm_forces* f, const mjData* d, double* qfrc) {
  double delta[3 * f->n], ext_all[f->nwave || f->air ? 3 * f->n : 1];
  disturbance(f, d->time, delta);
  if (f->nwave || f->air) {
    environment_forces(f, d, ext_all);
    if (!f->craft)  // the paper's hulls: (1b)'s delta = tau_env / (m11, m22, m33); the fluid plant's bodies: a force
      for (int j = 0; j < 3 * f->n; j++) delta[j] += ext_all[j] / (f->fluid ? f->mass[j] : f->plant.m[j]);
  }
  for (int i = 0; i < f->n; i++) {
    const int* qa = f->qadr + 3 * i;
    const int* da = f->dadr + 3 * i;
    double th = d->qpos[qa[2]], c = cos(th), s = sin(th);
    double qd0 = d->qvel[da[0]], qd1 = d->qvel[da[1]], w = d->qvel[da[2]];
    const double* dl = delta + 3 * i;
    double acc[3];
    if (f->fluid) {
      acc[0] = c * dl[0] - s * dl[1];
      acc[1] = s * dl[0] + c * dl[1];
      acc[2] = dl[2];
    } else {
      double v[3] = {c * qd0 + s * qd1, -s * qd0 + c * qd1, w}, vdot[3], ext[3] = {0.0, 0.0, 0.0};
      if (f->craft && (f->nwave || f->air)) ext[0] = ext_all[3 * i], ext[1] = ext_all[3 * i + 1], ext[2] = ext_all[3 * i + 2];
      if (!f->current) {
        model_acceleration(f, d, i, v, ext, vdot);
        for (int k = 0; k < 3; k++) vdot[k] += dl[k];
      } else {
        double p[2] = {d->qpos[qa[0]], d->qpos[qa[1]]}, pd[2] = {qd0, qd1}, vc[2], rate[2];
        current_at(f, p, pd, d->time, vc, rate);
        double ucx = c * vc[0] + s * vc[1], ucy = -s * vc[0] + c * vc[1];
        double rel[3] = {v[0] - ucx, v[1] - ucy, v[2] - 0.0};
        model_acceleration(f, d, i, rel, ext, vdot);
        for (int k = 0; k < 3; k++) vdot[k] += dl[k];
        vdot[0] += w * ucy + c * rate[0] + s * rate[1];
        vdot[1] += -w * ucx - s * rate[0] + c * rate[1];
      }
      double ax = vdot[0] - w * v[1], ay = vdot[1] + w * v[0];
      acc[0] = c * ax - s * ay;
      acc[1] = s * ax + c * ay;
      acc[2] = vdot[2];
    }
    for (int k = 0; k < 3; k++) qfrc[da[k]] += f->mass[3 * i + k] * acc[k];
    const double* t = f->thrust_dir + 3 * i;  // the surge motor's force, world frame
    double F = f->thrust[i], thrust[3] = {c * t[0] - s * t[1], s * t[0] + c * t[1], t[2]};
    for (int k = 0; k < 3; k++) qfrc[da[k]] += F * thrust[k];
  }
}

// The mjcb_passive of every native plant: dispatch by MjData, else the previous callback.
void fm_passive(const mjModel* m, mjData* d) {
  for (int k = 0; k < FM_MAX_PLANTS; k++)
    if (__atomic_load_n(&registry[k].data, __ATOMIC_ACQUIRE) == d) {
      add_forces(registry[k].forces, d, d->qfrc_passive);
      return;
    }
  if (fallback) fallback(m, d);
}

int fm_register(const mjData* d, const fm_forces* f) {
  for (int k = 0; k < FM_MAX_PLANTS; k++)
    if (!registry[k].data) {
      registry[k].forces = f;
      __atomic_store_n(&registry[k].data, d, __ATOMIC_RELEASE);
      return 0;
    }
  return -1;
}

void fm_unregister(const mjData* d) {
  for (int k = 0; k < FM_MAX_PLANTS; k++)
    if (registry[k].data == d) __atomic_store_n(&registry[k].data, (const mjData*)0, __ATOMIC_RELEASE);
}

void fm_set_fallback(mjfGeneric f) { fallback = f; }

// ---------------------------------------------------------------------------------------
// The network's controller (network.NetworkController with a perfect network)



// leader._smootherstep
static void smootherstep(double x, double out[3]) {
  if (x <= 0.0) { out[0] = out[1] = out[2] = 0.0; return; }
  if (x >= 1.0) { out[0] = 1.0; out[1] = 0.0; out[2] = x - 0.5; return; }
  out[0] = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
  out[1] = 30.0 * x * x * (1.0 - x) * (1.0 - x);
  out[2] = x * x * x * x * (2.5 + x * (-3.0 + x));
}

// leader.LeaderSchedule.targets: u, du, r, dr, turned
static void targets(const fm_loop* c, double t, double out[5]) {
  double u = c->start_speed, du = 0, r = c->start_yaw_rate, dr = 0, turned = c->start_yaw_rate * t;
  double prev_u = c->start_speed, prev_r = c->start_yaw_rate, start = 0, T = c->transition;
  for (int k = 0; k < c->nseg; k++) {
    const double* seg = c->seg + 3 * k;
    double centre = k == 0 ? 0.5 * T : start;
    double x0 = 0.5 - centre / T, s[3], s0[3];
    smootherstep((t - centre) / T + 0.5, s);
    smootherstep(x0, s0);
    double step_u = seg[1] - prev_u, step_r = seg[2] - prev_r;
    u += step_u * s[0];
    du += step_u * s[1] / T;
    r += step_r * s[0];
    dr += step_r * s[1] / T;
    turned += step_r * T * (s[2] - s0[2]);
    prev_u = seg[1], prev_r = seg[2];
    start += seg[0];
  }
  out[0] = u, out[1] = du, out[2] = r, out[3] = dr, out[4] = turned;
}

// leader.LeaderAutopilot.step
static void autopilot(fm_loop* c, double t, double heading, const double v[3], double tau[2]) {
  if (!c->leader_set) c->leader_set = 1, c->leader_heading0 = heading;
  double tg[5], f[3], k = c->autopilot_gain;
  targets(c, t, tg);
  body_acceleration(&c->nominal, c->leader, v, f);
  double heading_error = heading - (c->leader_heading0 + tg[4]);
  tau[0] = tg[1] + k * (tg[0] - v[0]) - f[0];
  tau[1] = tg[3] - 2 * k * (v[2] - tg[2]) - k * k * heading_error - f[2];
}

// leader._smootherstep_curvature and LeaderSchedule.yaw_rate_curvature: r_d_ddot
static double yaw_rate_curvature(const fm_loop* c, double t) {
  double out = 0, prev_r = c->start_yaw_rate, start = 0, T = c->transition;
  for (int k = 0; k < c->nseg; k++) {
    const double* seg = c->seg + 3 * k;
    double centre = k == 0 ? 0.5 * T : start, x = (t - centre) / T + 0.5;
    double curvature = (x > 0.0 && x < 1.0) ? 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) : 0.0;
    out += (seg[2] - prev_r) * curvature / (T * T);
    prev_r = seg[2];
    start += seg[0];
  }
  return out;
}

// leader.LeaderAutopilot.frame: psi_d and three derivatives (after autopilot fixed theta(0))
static void leader_frame(const fm_loop* c, double t, double out[4]) {
  double tg[5];
  targets(c, t, tg);
  out[0] = c->leader_heading0 + tg[4], out[1] = tg[2], out[2] = tg[3], out[3] = yaw_rate_curvature(c, t);
}

// formation.blend: B(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7 and three derivatives
static void blend(double x, double out[4]) {
  if (x <= 0.0) { out[0] = out[1] = out[2] = out[3] = 0.0; return; }
  if (x >= 1.0) { out[0] = 1.0; out[1] = out[2] = out[3] = 0.0; return; }
  double x2 = x * x, x3 = x2 * x;
  out[0] = x3 * x * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)));
  out[1] = 140.0 * x3 * (1.0 - x) * (1.0 - x) * (1.0 - x);
  out[2] = 420.0 * x2 * (1.0 - x) * (1.0 - x) * (1.0 - 2.0 * x);
  out[3] = 840.0 * x * (1.0 - x) * (1.0 - 5.0 * x + 5.0 * x2);
}

// formation.Formation.body_offset of link l: out (4, 2), b and three derivatives
static void body_offset(const fm_loop* c, int l, double t, double out[8]) {
  int nl = c->link_start[c->nf];
  const double* d0 = c->shape_offset + 2 * l;
  for (int a = 0; a < 8; a++) out[a] = 0.0;
  out[0] = d0[0], out[1] = d0[1];
  for (int k = 1; k < c->nshapes; k++) {
    const double* d = c->shape_offset + 2 * ((long)k * nl + l);
    const double* p = c->shape_offset + 2 * ((long)(k - 1) * nl + l);
    double b[4], T = c->shape_transition, scale = 1.0;
    blend((t - c->shape_start[k]) / T, b);
    for (int j = 0; j < 4; j++, scale /= T)
      for (int a = 0; a < 2; a++) out[2 * j + a] += (d[a] - p[a]) * b[j] * scale;
  }
}

// formation.rotate_offsets: d (4, 2) = derivatives of R(psi) b from b's and the frame's
static void rotate_offsets(const double b[8], const double frame[4], double d[8]) {
  double w = frame[1], a = frame[2], j = frame[3], in[8], s0[2], s1[2], s2[2];
  s0[0] = -b[1], s0[1] = b[0], s1[0] = -b[3], s1[1] = b[2], s2[0] = -b[5], s2[1] = b[4];
  for (int k = 0; k < 2; k++) {
    in[k] = b[k];
    in[2 + k] = b[2 + k] + w * s0[k];
    in[4 + k] = b[4 + k] + 2 * w * s1[k] + a * s0[k] - w * w * b[k];
    in[6 + k] = b[6 + k] + 3 * w * s2[k] + 3 * a * s1[k] - 3 * w * w * b[2 + k] + j * s0[k] - 3 * w * a * b[k]
                - w * w * w * s0[k];
  }
  double cs = cos(frame[0]), sn = sin(frame[0]);
  for (int r = 0; r < 4; r++)
    d[2 * r] = in[2 * r] * cs - in[2 * r + 1] * sn, d[2 * r + 1] = in[2 * r] * sn + in[2 * r + 1] * cs;
}

// formation.received_frame of follower f's messages (their slots [7]-[11], fleet.h FM_SIZES);
// returns whether any carries one
static int received_frame(const fm_loop* c, int f, const double* msgs, double out[4]) {
  double total = 0, first = 0, sum[4] = {0, 0, 0, 0};
  int any = 0;
  for (int l = c->link_start[f]; l < c->link_start[f + 1]; l++) {
    const double* msg = msgs + FM_MSG * (l - c->link_start[f]);
    if (!msg[7]) continue;
    if (!any) first = msg[8], any = 1, memcpy(out, msg + 8, sizeof(double) * 4);
    double w = c->weight[l];
    total += w;
    sum[0] += w * (first + remainder(msg[8] - first, 2 * M_PI));
    for (int k = 1; k < 4; k++) sum[k] += w * msg[8 + k];
  }
  if (any && total > 0)
    for (int k = 0; k < 4; k++) out[k] = sum[k] / total;
  return any;
}

// broadcast.make_broadcast: slots [0]-[6] of a message (fleet.h FM_SIZES); the frame's [7]-[11] are the caller's
static void broadcast(const fm_loop* c, int i, double heading, const double v[3], const double tau[2],
                      double msg[7]) {
  double vdot[3], J[9], vddot[3];
  body_acceleration(&c->nominal, i, v, vdot);
  vdot[0] += tau[0];
  vdot[2] += tau[1];
  body_acceleration_jacobian(&c->nominal, i, v, J);
  for (int r = 0; r < 3; r++) vddot[r] = J[3 * r] * vdot[0] + J[3 * r + 1] * vdot[1] + J[3 * r + 2] * vdot[2];
  double w = v[2];
  double ab[2] = {vdot[0] - w * v[1], vdot[1] + w * v[0]};
  double abd[2] = {vddot[0] - vdot[2] * v[1] - w * vdot[1], vddot[1] + vdot[2] * v[0] + w * vdot[0]};
  double jb[2] = {abd[0] + w * -ab[1], abd[1] + w * ab[0]};
  double cs = cos(heading), sn = sin(heading);
  msg[0] = heading;
  msg[1] = cs * v[0] - sn * v[1], msg[2] = sn * v[0] + cs * v[1];
  msg[3] = cs * ab[0] - sn * ab[1], msg[4] = sn * ab[0] + cs * ab[1];
  msg[5] = cs * jb[0] - sn * jb[1], msg[6] = sn * jb[0] + cs * jb[1];
}

// broadcast.lift
static double lift(double angle, double near) { return near + remainder(angle - near, 2.0 * M_PI); }

// reference.turning_limit: rate kept up to 0.75 limit (TURNING_KNEE), bent (C^2) towards +-limit;
// *slope its derivative
static double turning_limit(double rate, double limit, double* slope) {
  double knee = 0.75 * limit, span = limit - knee;
  if (fabs(rate) <= knee) return *slope = 1.0, rate;
  double t = tanh((fabs(rate) - knee) / span);
  *slope = 1.0 - t * t;
  return copysign(knee + span * t, rate);
}

// reference.feasible_motion; returns FM_SPEED_SINGULAR under the literal treatment at vx_bar == 0
static int feasible_motion(const fm_loop* c, int i, double heading, const double vel[2], const double acc[2],
                           const double jerk[2], double vbar[2], double* omega, double vdot[2],
                           double* omega_dot, int* active, double* residual) {
  double cs = cos(heading), sn = sin(heading);
  double vx = cs * vel[0] + sn * vel[1], vy = -sn * vel[0] + cs * vel[1];
  double ax = cs * acc[0] + sn * acc[1], ay = -sn * acc[0] + cs * acc[1];
  double jy = -sn * jerk[0] + cs * jerk[1];
  double sigma2 = c->sigma * c->sigma, gain = 0, gain_slope = 0;
  const double* m = c->nominal.m + 3 * i;
  double d22 = c->nominal.d[3 * i + 1], a22 = c->nominal.alpha[3 * i + 1];
  double k = 1.0 / (m[0] / m[1] - 1.0);
  double sway = vy ? -d22 * power(vy, a22) * copysign(1.0, vy) / m[1] : 0.0;  // VesselModel.sway_damping
  double slope = -d22 * a22 * power(vy, a22 - 1.0) / m[1];                 // .sway_damping_slope
  double numerator = sway - ay, vx_dot, vy_dot;
  if (c->low_speed == FM_SPEED_bounded) {
    double n = k * numerator, fade = exp(-vx * vx / sigma2), w2 = c->max_yaw_rate * c->max_yaw_rate;
    double low = sigma2 + n * n / w2, den = vx * vx + fade * low;
    double inner = n * vx / den, limit_slope;
    *omega = turning_limit(inner, c->max_yaw_rate, &limit_slope);
    double kept = (vx * vx / den) * (inner != 0.0 ? *omega / inner : 1.0);
    *active = 1.0 - kept > 0.01;  // reference.LOW_SPEED_ACTIVE_FRACTION
    vx_dot = *omega * vy + ax, vy_dot = -*omega * vx + ay;
    double n_dot = k * (slope * vy_dot - (-*omega * ax + jy));
    double den_dot = 2.0 * vx * vx_dot * (1.0 - fade * low / sigma2) + 2.0 * fade * n * n_dot / w2;
    *omega_dot = limit_slope * ((n_dot * vx + n * vx_dot) * den - n * vx * den_dot) / (den * den);
  } else {
    if (c->low_speed == FM_SPEED_literal) {
      if (vx == 0.0) return FM_SPEED_SINGULAR;
      gain = 1.0 / vx, gain_slope = -1.0 / (vx * vx), *active = 0;
    } else {
      double den = vx * vx + sigma2;
      gain = vx / den, gain_slope = (sigma2 - vx * vx) / (den * den);
      *active = sigma2 / den > 0.01;  // reference.LOW_SPEED_ACTIVE_FRACTION
    }
    *omega = k * numerator * gain;
    vx_dot = *omega * vy + ax, vy_dot = -*omega * vx + ay;
    double numerator_dot = slope * vy_dot - (-*omega * ax + jy);
    *omega_dot = k * (numerator_dot * gain + numerator * gain_slope * vx_dot);
  }
  vbar[0] = vx, vbar[1] = vy, vdot[0] = vx_dot, vdot[1] = vy_dot;
  *residual = (m[0] / m[1] - 1.0) * vx * *omega - numerator;
  return FM_OK;
}

// One follower at one control instant: what follower() is given, then what its steps compute
// in turn (reference.Reference, then controller.error_terms)
typedef struct {
  int f, i;              // follower f (breadth-first order) is vessel i = c->order[f]
  double t, heading;     // the instant, s; own theta_i, rad
  const double* v;       // (3,) own body velocity
  const double* frame;   // (4,) the received formation frame (received_frame); NULL: none
  const double* rel;     // (links, 2) p_j - p_i on each of f's links, m
  const double* msgs;    // (links, FM_MSG) the message heard on each link
  double error[2], vel[2], acc[2], jerk[2];  // the position error (8) and p_bar's derivatives
  double th_bar, vbar[2], wb, vbd[2], wbd;   // theta_bar, and feasible_motion's (12)-(13)
  int active;                                // the low-speed treatment was active
  double residual;                           // and the residual of (12) it left, m/s^2
  double z[3], psi, drift[2];                // z (14), Psi (21), tau - u of (18)-(19)
} follower_instant;

// This instant's outputs: tau (n, 2), and the record's rows z, errors (nf, 3), psi, low_speed,
// sway_residual (nf,)
typedef struct {
  double *tau, *z, *err, *psi;
  unsigned char* low;
  double* res;
} instant_out;

// formation.link_offsets for link l: d_ij(t) and its three derivatives, (4, 2) (Remark 2)
static void link_offsets(const fm_loop* c, int l, double t, const double* frame, double d[8]) {
  double constant[8] = {c->offset[2 * l], c->offset[2 * l + 1], 0, 0, 0, 0, 0, 0};
  memcpy(d, constant, sizeof(double) * 8);
  if (c->timevarying) {
    double b[8], none[4] = {0, 0, 0, 0};
    body_offset(c, l, t, b);
    if (c->leader_frame) rotate_offsets(b, frame ? frame : none, d);
    else memcpy(d, b, sizeof(double) * 8);
  }
}

// reference.ReferenceGenerator.update's sums over the links: the error (8), p_bar's velocity, acceleration, jerk
static void neighbour_terms(const fm_loop* c, follower_instant* st) {
  int f = st->f;
  double *error = st->error, *vel = st->vel, *acc = st->acc, *jerk = st->jerk;
  for (int k = 0; k < 2; k++) error[k] = vel[k] = acc[k] = jerk[k] = 0;
  for (int l = c->link_start[f]; l < c->link_start[f + 1]; l++) {
    double w = c->weight[l], d[8];
    const double* msg = st->msgs + FM_MSG * (l - c->link_start[f]);
    link_offsets(c, l, st->t, st->frame, d);
    for (int k = 0; k < 2; k++) {
      error[k] -= w * (st->rel[2 * (l - c->link_start[f]) + k] + d[k]);
      vel[k] += w * msg[1 + k];
      acc[k] += w * msg[3 + k];
      jerk[k] += w * msg[5 + k];
    }
    if (c->timevarying)
      for (int k = 0; k < 2; k++) vel[k] += w * d[2 + k], acc[k] += w * d[4 + k], jerk[k] += w * d[6 + k];
  }
}

// broadcast.weighted_heading of the headings heard, lifted next to the own heading
static double weighted_heading(const fm_loop* c, const follower_instant* st) {
  double s = 0, co = 0;
  for (int l = c->link_start[st->f]; l < c->link_start[st->f + 1]; l++) {
    const double* msg = st->msgs + FM_MSG * (l - c->link_start[st->f]);
    s += c->weight[l] * sin(msg[0]);
    co += c->weight[l] * cos(msg[0]);
  }
  return lift((s || co) ? atan2(s, co) : st->heading, st->heading);
}

// reference.ReferenceGenerator._initial_heading: theta_bar(0)
static double initial_heading(const fm_loop* c, const follower_instant* st) {
  double heading = st->heading;
  const double *vel = st->vel, *acc = st->acc;
  if (c->initial_heading == FM_HEADING_own) return heading;
  if (c->initial_heading == FM_HEADING_motion) {
    if (hypot(vel[0], vel[1]) > c->sigma) return lift(atan2(vel[1], vel[0]), heading);
    if (hypot(acc[0], acc[1]) > 1e-9) return lift(atan2(acc[1], acc[0]), heading);
  }
  return weighted_heading(c, st);
}

// reference.ReferenceGenerator.update: the reference now; FM_SPEED_SINGULAR as feasible_motion
static int reference_update(fm_loop* c, follower_instant* st) {
  int f = st->f;
  neighbour_terms(c, st);
  if (!c->theta_set[f]) c->theta_bar[f] = initial_heading(c, st), c->theta_set[f] = 1;
  st->th_bar = c->theta_bar[f];
  if (feasible_motion(c, st->i, st->th_bar, st->vel, st->acc, st->jerk, st->vbar, &st->wb, st->vbd, &st->wbd,
                      &st->active, &st->residual))
    return FM_SPEED_SINGULAR;
  c->last[2 * f] = st->wb, c->last[2 * f + 1] = st->wbd;
  return FM_OK;
}

// controller.error_terms: z (14), Psi (21) and the drift of (18)-(19)
static void error_terms(const fm_loop* c, follower_instant* st) {
  const double *vi = st->v, *vel = st->vel, *error = st->error, *vbar = st->vbar, *vbd = st->vbd;
  double heading = st->heading, th_bar = st->th_bar, wb = st->wb, wbd = st->wbd;
  double vx = vi[0], vy = vi[1], w = vi[2];
  double cs = cos(heading), sn = sin(heading);
  double pdot[2] = {cs * vx - sn * vy, sn * vx + cs * vy};
  double dv[2] = {pdot[0] - vel[0], pdot[1] - vel[1]};
  double lam[2] = {c->lambda1, c->lambda2};
  double e_theta = heading - th_bar;
  double t0 = dv[0] + lam[0] * error[0], t1 = dv[1] + lam[1] * error[1];
  double z[3] = {cs * t0 + sn * t1, -sn * t0 + cs * t1, w - wb + c->lambda3 * e_theta};
  double g[2] = {cs * (lam[0] * dv[0]) + sn * (lam[1] * dv[1]), -sn * (lam[0] * dv[0]) + cs * (lam[1] * dv[1])};
  double ce = cos(e_theta), se = sin(e_theta);
  double a = vbd[0] - wb * vbar[1], b = vbd[1] + wb * vbar[0], fv[3];
  body_acceleration(&c->nominal, st->i, vi, fv);
  double psi = w * vx + se * a - ce * b + g[1] + fv[1];
  double drift[2] = {w * vy + ce * a + se * b - g[0] - fv[0], wbd - c->lambda3 * (w - wb) - fv[2]};
  memcpy(st->z, z, sizeof z), st->psi = psi, memcpy(st->drift, drift, sizeof drift);
}

// controller.yaw_target: alpha, the unfiltered target of z3 (rad/s); *slope: b = dPsi/dz3
static double yaw_target(const fm_loop* c, const follower_instant* st, double* slope) {
  const double *mi = c->nominal.m + 3 * st->i, *z = st->z;
  double vx = st->v[0], psi = st->psi;
  double slope_b = (1.0 - mi[0] / mi[1]) * vx, psi0 = psi - slope_b * z[2], A = c->target_bound;
  double x = slope_b * (psi0 + c->sway_gain * z[1]) / ((slope_b * slope_b + c->slope_scale * c->slope_scale) * A);
  *slope = slope_b;
  return -A * tanh(x);
}

// controller.FollowerController.step, "backstepping": alpha_f, the filtered yaw_target, and u2
static double backstepping_yaw(fm_loop* c, const follower_instant* st) {
  int f = st->f;
  const double* z = st->z;
  double slope_b, alpha = yaw_target(c, st, &slope_b);
  if (!c->target_set[f]) c->target[f] = alpha, c->target_set[f] = 1;
  double target = c->target[f], rate = (alpha - target) / c->target_filter;
  double u2 = rate - c->k3 * (z[2] - target) - c->k2 * slope_b * z[1];
  c->target[f] = target + c->period * rate;
  return u2;
}

// controller.FollowerController.yaw_feedback: u2 of the "literal" or "bounded" (23) into *out;
// FM_YAW_SINGULAR (*detail = Psi z2) where it divides by zero
static int yaw_feedback(const fm_loop* c, const follower_instant* st, double* out, double* detail) {
  const double* z = st->z;
  double psi = st->psi, u2;
  double cross = psi * z[1], den = z[2] * z[2];
  if (c->yaw_law == FM_YAW_bounded) {
    den += c->epsilon * c->epsilon;
    if (c->psi_ratio_bound) den += (psi / c->psi_ratio_bound) * (psi / c->psi_ratio_bound);
    if (c->yaw_gain_bound) den += c->k2 * fabs(cross) / c->yaw_gain_bound;
  }
  if (den == 0.0) {
    if (cross != 0.0) { *detail = cross; return FM_YAW_SINGULAR; }
    u2 = 0.0;
  } else {
    u2 = -c->k3 * z[2] - c->k2 * cross * z[2] / den;
  }
  *out = u2;
  return FM_OK;
}

// controller.FollowerController.step: tau = u + drift (18)-(19), with the surge input u1 = -k1 z1 (22)
static void held_input(const fm_loop* c, const follower_instant* st, double u2, double tau[2]) {
  const double *z = st->z, *drift = st->drift;
  tau[0] = -c->k1 * z[0] + drift[0];
  tau[1] = u2 + drift[1];
}

// reference.ReferenceGenerator.advance: theta_bar over one control period
static void advance_reference(fm_loop* c, const follower_instant* st) {
  int f = st->f;
  double h = c->period, wb = st->wb, wbd = st->wbd;
  c->theta_bar[f] += h * wb + 0.5 * h * h * wbd;
}

// controller.PaperLaw.extras: follower f's row of the record's z, errors, psi, low_speed, sway_residual
static void write_row(const follower_instant* st, const instant_out* out) {
  int f = st->f;
  for (int k = 0; k < 3; k++) out->z[3 * f + k] = st->z[k];
  double* err = out->err + 3 * f;
  err[0] = st->error[0], err[1] = st->error[1], err[2] = st->heading - st->th_bar;
  out->psi[f] = st->psi;
  out->low[f] = (unsigned char)st->active;
  out->res[f] = st->residual;
}

// controller.FollowerController.step for one follower: its tau and record row; returns a status
static int follower(fm_loop* c, follower_instant* st, const instant_out* out, double* detail) {
  int status = reference_update(c, st);
  if (status) return status;
  error_terms(c, st);
  double u2;
  if (c->yaw_law == FM_YAW_backstepping) u2 = backstepping_yaw(c, st);
  else if ((status = yaw_feedback(c, st, &u2, detail))) return status;
  held_input(c, st, u2, out->tau + 2 * st->i);
  advance_reference(c, st);
  write_row(st, out);
  return FM_OK;
}

// formation_mj.rl: an agent's follower holds the input it was given (its record row: nothing computed)
static void agent_input(const fm_loop* c, const follower_instant* st, const instant_out* out) {
  int f = st->f;
  out->tau[2 * st->i] = c->agent_tau[2 * f], out->tau[2 * st->i + 1] = c->agent_tau[2 * f + 1];
  for (int k = 0; k < 3; k++) out->z[3 * f + k] = out->err[3 * f + k] = NAN;
  out->psi[f] = out->res[f] = NAN;
  out->low[f] = 0;
}

// draws.splitmix64
static uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// draws.uniform: [0, 1) from the key (seed, instant, link, component)
double fm_uniform(uint64_t seed, uint64_t instant, uint64_t link, uint64_t component) {
  uint64_t x = splitmix64(seed ^ 0x6E6574ull);  // draws.NETWORK_STREAM
  x = splitmix64(x ^ instant);
  x = splitmix64(x ^ link);
  x = splitmix64(x ^ component);
  return (double)(x >> 11) * 0x1.0p-53;
}

// draws.normal
double fm_normal(uint64_t seed, uint64_t instant, uint64_t link, uint64_t pair) {
  double u1 = fm_uniform(seed, instant, link, 2 * pair + 1), u2 = fm_uniform(seed, instant, link, 2 * pair + 2);
  return sqrt(-2.0 * log(1.0 - u1)) * cos(2.0 * M_PI * u2);
}

// network.NetworkController._degrade for link l (sender j): the message in place, the relative position
static void degrade(fm_loop* c, int l, int j, double msg[FM_MSG], double rel[2]) {
  uint64_t seed = (uint64_t)c->fault_seed, k = (uint64_t)c->instant;
  if (c->delay_steps && c->sent_count)
    memcpy(msg, c->sent + ((long)c->sent_head * c->n + j) * FM_MSG, sizeof(double) * FM_MSG);
  if (c->loss_probability && c->has_held[l] && fm_uniform(seed, k, l, 0) < c->loss_probability) {
    memcpy(msg, c->held + FM_MSG * l, sizeof(double) * FM_MSG);  // lost: hold the last one received on this link
  } else {
    if (c->velocity_noise)
      for (int a = 0; a < 2; a++) msg[1 + a] = msg[1 + a] + c->velocity_noise * fm_normal(seed, k, l, a);
    memcpy(c->held + FM_MSG * l, msg, sizeof(double) * FM_MSG), c->has_held[l] = 1;
  }
  if (c->position_noise)
    for (int a = 0; a < 2; a++) rel[a] += c->position_noise * fm_normal(seed, k, l, 2 + a);
}

// network.NetworkController.step: tau (n, 2) from q (n, 3) and body v (n, 3)
static int network_step(fm_loop* c, double t, const double* q, const double* v, double* tau, double* z,
                        double* err, double* psi, unsigned char* low, double* res, double* detail) {
  int n = c->n;
  double now[FM_MSG * n], msgs[FM_MSG * n];
  int has_now[n];
  memset(has_now, 0, sizeof(int) * n);
  memset(now, 0, sizeof(double) * FM_MSG * n);
  instant_out out = {tau, z, err, psi, low, res};
  int L = c->leader;
  autopilot(c, t, q[3 * L + 2], v + 3 * L, tau + 2 * L);
  broadcast(c, L, q[3 * L + 2], v + 3 * L, tau + 2 * L, now + FM_MSG * L);
  if (c->leader_frame) now[FM_MSG * L + 7] = 1, leader_frame(c, t, now + FM_MSG * L + 8);
  has_now[L] = 1;
  for (int f = 0; f < c->nf; f++) {
    int i = c->order[f], start = c->link_start[f];
    double rel[2 * (c->link_start[f + 1] - start) + 1];
    for (int l = start; l < c->link_start[f + 1]; l++) {  // NetworkController._message
      int j = c->neighbour[l];
      double* msg = msgs + FM_MSG * (l - start);
      if (has_now[j]) memcpy(msg, now + FM_MSG * j, sizeof(double) * FM_MSG);
      else if (c->has_previous[j]) memcpy(msg, c->previous + FM_MSG * j, sizeof(double) * FM_MSG);
      else {
        double zero[2] = {0, 0};
        memset(msg, 0, sizeof(double) * FM_MSG);
        broadcast(c, j, q[3 * j + 2], v + 3 * j, zero, msg);
      }
      for (int a = 0; a < 2; a++) rel[2 * (l - start) + a] = q[3 * j + a] - q[3 * i + a];
      if (c->faulty) degrade(c, l, j, msg, rel + 2 * (l - start));
    }
    double frame[4] = {0, 0, 0, 0};
    int framed = c->leader_frame && received_frame(c, f, msgs, frame);
    if (c->agent[f])  // what it heard: the agent's next observation (agent_observation)
      memcpy(c->received + FM_MSG * start, msgs, sizeof(double) * FM_MSG * (c->link_start[f + 1] - start));
    follower_instant st = {.f = f, .i = i, .t = t, .heading = q[3 * i + 2], .v = v + 3 * i,
                           .frame = framed ? frame : 0, .rel = rel, .msgs = msgs};
    if (c->agent[f]) agent_input(c, &st, &out);
    else {
      int status = follower(c, &st, &out, detail);
      if (status) return status;
    }
    broadcast(c, i, q[3 * i + 2], v + 3 * i, tau + 2 * i, now + FM_MSG * i);
    if (framed) now[FM_MSG * i + 7] = 1, memcpy(now + FM_MSG * i + 8, frame, sizeof(double) * 4);  // relayed
    has_now[i] = 1;
  }
  for (int j = 0; j < n; j++)
    if (has_now[j])
      memcpy(c->previous + FM_MSG * j, now + FM_MSG * j, sizeof(double) * FM_MSG), c->has_previous[j] = 1;
  if (c->delay_steps) {  // NetworkController._sent: the last delay_steps instants' messages
    int slot = c->sent_head;
    if (c->sent_count < c->delay_steps) slot = (c->sent_head + c->sent_count++) % c->delay_steps;
    else c->sent_head = (c->sent_head + 1) % c->delay_steps;
    memcpy(c->sent + (long)slot * n * FM_MSG, now, sizeof(double) * FM_MSG * n);
  }
  c->instant++;
  return FM_OK;
}

// MujocoPlant.state: poses q (n, 3) and body velocities v (n, 3) of the n vessels whose
// joints start at qpos indices qadr and dof indices dadr (3 per vessel)
void fm_state(const mjData* d, int n, const int* qadr, const int* dadr, double* q, double* v) {
  for (int i = 0; i < n; i++) {
    const int* qa = qadr + 3 * i;
    const int* da = dadr + 3 * i;
    for (int a = 0; a < 3; a++) q[3 * i + a] = d->qpos[qa[a]];
    double cs = cos(q[3 * i + 2]), sn = sin(q[3 * i + 2]);
    double qd0 = d->qvel[da[0]], qd1 = d->qvel[da[1]];
    v[3 * i] = cs * qd0 + sn * qd1, v[3 * i + 1] = -sn * qd0 + cs * qd1, v[3 * i + 2] = d->qvel[da[2]];
  }
}

// MujocoPlant.advance's contact count: counters[0] steps ending in contact, [1] onsets, [2] touching
static void count_contacts(const mjData* d, long* counters) {
  long touching = d->ncon > 0;
  counters[0] += touching;
  counters[1] += touching && !counters[2];
  counters[2] = touching;
}

// MujocoPlant._problem: a MuJoCo warning, or a non-finite or huge (mju_isBad) state
static int check_state(const mjModel* m, const mjData* d) {
  for (int w = 0; w < mjNWARNING; w++)
    if (d->warning[w].number) return FM_WARNING;
  for (int j = 0; j < m->nq; j++)
    if (!(fabs(d->qpos[j]) <= mjMAXVAL)) return FM_NONFINITE;
  for (int j = 0; j < m->nv; j++)
    if (!(fabs(d->qvel[j]) <= mjMAXVAL)) return FM_NONFINITE;
  return FM_OK;
}

// One instant's rows: state q, v (n, 3), inputs tau (n, 2), and the followers' z, errors,
// references (nf, 3), psi, low_speed, sway_residual (nf,)
typedef struct {
  double *q, *v, *tau, *z, *err, *ref, *psi, *res;
  unsigned char* low;
} instant_rows;

// simulation.run's loop body up to the hold: the state now and every vessel's input for it
static int control_instant(fm_loop* c, const mjData* d, double t, const instant_rows* w, double* detail) {
  int n = c->n, nf = c->nf;
  fm_state(d, n, c->qadr, c->dadr, w->q, w->v);
  memset(w->tau, 0, sizeof(double) * 2 * n);
  int status = network_step(c, t, w->q, w->v, w->tau, w->z, w->err, w->psi, w->low, w->res, detail);
  if (status) {  // like the Python loop: this instant's state is recorded, nothing computed from it
    for (int j = 0; j < 2 * n; j++) w->tau[j] = NAN;
    for (int j = 0; j < 3 * nf; j++) w->z[j] = w->err[j] = NAN;
    for (int j = 0; j < nf; j++) w->psi[j] = w->res[j] = NAN, w->low[j] = 0;
    return status;
  }
  for (int f = 0; f < nf; f++)
    for (int a = 0; a < 3; a++) w->ref[3 * f + a] = w->q[3 * c->order[f] + a] - w->err[3 * f + a];
  for (int j = 0; j < 2 * n; j++)
    if (!isfinite(w->tau[j])) return FM_BAD_INPUT;
  return FM_OK;
}

// MujocoPlant.advance: tau (n, 2) held for one control period, the state checked after each step
static int hold(mjModel* m, mjData* d, fm_loop* c, const double* tau, void (*mj_step)(const mjModel*, mjData*)) {
  for (int i = 0; i < c->n; i++) {
    d->ctrl[c->aadr[i]] = c->gear[2 * i + 1] * tau[2 * i + 1];
    double limit = c->surge_limit[i];
    c->thrust[i] = fmin(fmax(c->gear[2 * i] * tau[2 * i], -limit), limit);
  }
  if (c->wind) {
    double tw = c->physics_steps * c->step;
    for (int a = 0; a < 2; a++)
      m->opt.wind[a] = c->wv0[a] + (c->wperiod ? c->wamp[a] * sin(2 * M_PI / c->wperiod * tw) : 0.0);
  }
  d->time = c->physics_steps * c->step;
  for (int s = 0; s < c->substeps; s++) {
    mj_step(m, d);
    c->physics_steps++;
    count_contacts(d, &c->contact_steps);  // contact_steps, contact_onsets, touching: consecutive longs
    int status = check_state(m, d);  // at once: stepping on from a bad state can crash MuJoCo
    if (status) return status;
  }
  return FM_OK;
}

// simulation.run's loop for control instants k0 .. k1 - 1 (k1 - 1 == last: record only).
// Returns a status; *k_out is the instant it stopped at (see simulation.run for the rows kept).
int fm_run(mjModel* m, mjData* d, fm_loop* c, fm_record* r, int k0, int k1, int last, int* k_out,
           double* detail, void (*mj_step)(const mjModel*, mjData*)) {
  int n = c->n, nf = c->nf;
  for (int k = k0; k < k1; k++) {
    *k_out = k;
    instant_rows w = {r->poses + (long)k * n * 3, r->velocities + (long)k * n * 3, r->inputs + (long)k * n * 2,
                      r->z + (long)k * nf * 3, r->errors + (long)k * nf * 3, r->references + (long)k * nf * 3,
                      r->psi + (long)k * nf, r->sway_residual + (long)k * nf, r->low_speed + (long)k * nf};
    int status = control_instant(c, d, k * c->period, &w, detail);
    if (status) return status;
    if (k == last) break;
    if ((status = hold(m, d, c, w.tau, mj_step))) return status;
  }
  *k_out = k1;
  return FM_OK;
}

// formation_mj.rl.design.observation: follower f's observation at time t from the state q, v
// (n, 3): cos and sin of its heading, its body velocity, then per link the neighbour's
// relative position, the offset d_ij(t), and the velocity and acceleration of the message
// the link delivered at the last instant (each neighbour's zero-input message before any)
static void agent_observation(const fm_loop* c, int f, double t, const double* q, const double* v, double* out) {
  int i = c->order[f], start = c->link_start[f], nl = c->link_start[f + 1] - start;
  double msgs[FM_MSG * nl + 1], frame[4] = {0, 0, 0, 0};
  if (c->instant) memcpy(msgs, c->received + FM_MSG * start, sizeof(double) * FM_MSG * nl);
  else
    for (int l = 0; l < nl; l++) {
      int j = c->neighbour[start + l];
      double zero[2] = {0, 0};
      memset(msgs + FM_MSG * l, 0, sizeof(double) * FM_MSG);
      broadcast(c, j, q[3 * j + 2], v + 3 * j, zero, msgs + FM_MSG * l);
    }
  int framed = c->leader_frame && received_frame(c, f, msgs, frame);
  out[0] = cos(q[3 * i + 2]), out[1] = sin(q[3 * i + 2]);
  for (int a = 0; a < 3; a++) out[2 + a] = v[3 * i + a];
  for (int l = 0; l < nl; l++) {
    int j = c->neighbour[start + l];
    double d[8], *row = out + 5 + 8 * l;
    const double* msg = msgs + FM_MSG * l;
    link_offsets(c, start + l, t, framed ? frame : 0, d);
    row[0] = q[3 * j] - q[3 * i], row[1] = q[3 * j + 1] - q[3 * i + 1], row[2] = d[0], row[3] = d[1];
    row[4] = msg[1], row[5] = msg[2], row[6] = msg[3], row[7] = msg[4];
  }
}

// simulation.slots: |p_i - p_bar_i| of follower f at time t, m; d_ij(t) in the leader's
// true reference frame (after its first instant fixed theta(0))
static double slot_error(const fm_loop* c, int f, double t, const double* q) {
  int i = c->order[f];
  double frame[4] = {0, 0, 0, 0}, sum[2] = {0, 0};
  if (c->leader_frame) leader_frame(c, t, frame);
  for (int l = c->link_start[f]; l < c->link_start[f + 1]; l++) {
    int j = c->neighbour[l];
    double d[8];
    link_offsets(c, l, t, frame, d);
    for (int a = 0; a < 2; a++) sum[a] += c->weight[l] * (q[3 * j + a] - q[3 * i + a] + d[a]);
  }
  // p_i - p_bar_i as simulation.slots rounds it: p_bar_i = p_i + sum first
  double dx = q[3 * i] - (q[3 * i] + sum[0]), dy = q[3 * i + 1] - (q[3 * i + 1] + sum[1]);
  return sqrt(dx * dx + dy * dy);
}

// The agents' observations (agent_observation, one after another) at time t into obs, and
// their slot errors into error (NULL: none)
static void observe_agents(const fm_loop* c, int na, const int* agent_order, double t, const double* q,
                           const double* v, double* obs, double* error) {
  for (int a = 0, col = 0; a < na; a++) {
    int f = agent_order[a];
    agent_observation(c, f, t, q, v, obs + col);
    if (error) error[a] = slot_error(c, f, t, q);
    col += 5 + 8 * (c->link_start[f + 1] - c->link_start[f]);
  }
}

// fm_step_copies' arguments; a thread steps copies start .. stop - 1
typedef struct {
  mjModel** m;
  mjData** d;
  fm_loop** c;
  const int *skip, *agent_order;
  const double* tau;
  int na, width, start, stop;
  double *q, *v, *obs, *error;
  int* status;
  void (*mj_step)(const mjModel*, mjData*);
} copies_job;

static void step_copy_range(const copies_job* job) {
  int na = job->na;
  for (int e = job->start; e < job->stop; e++) {
    if (job->skip[e]) continue;
    fm_loop* ce = job->c[e];
    int n = ce->n, nf = ce->nf;
    double *qe = job->q + (long)e * n * 3, *ve = job->v + (long)e * n * 3, u[2 * n], z[3 * nf], err[3 * nf],
           ref[3 * nf], psi[nf], res[nf], detail = 0;
    unsigned char low[nf];
    for (int a = 0; a < na; a++)
      for (int k = 0; k < 2; k++) ce->agent_tau[2 * job->agent_order[a] + k] = job->tau[((long)e * na + a) * 2 + k];
    instant_rows w = {qe, ve, u, z, err, ref, psi, res, low};
    double t0 = ce->instant * ce->period, t;
    int s = control_instant(ce, job->d[e], t0, &w, &detail);
    if (!s && !(s = hold(job->m[e], job->d[e], ce, u, job->mj_step))) fm_state(job->d[e], n, ce->qadr, ce->dadr, qe, ve);
    t = s ? t0 : ce->instant * ce->period;  // failed: the last trusted state, observed at t0
    job->status[e] = s;
    observe_agents(ce, na, job->agent_order, t, qe, ve, job->obs + (long)e * job->width, job->error + (long)e * na);
  }
}

static void* copies_worker(void* arg) {
  step_copy_range((const copies_job*)arg);
  return 0;
}

// formation_mj.rl.vector: one control instant of each of `count` copies of a scene (loop
// c[e] on model m[e] and data d[e]) but those with skip[e], each copy's agents (followers
// agent_order (na,)) holding their rows of tau (count, na, 2). Writes each stepped copy's
// state after the instant (before it where the step failed) to q, v (count, n, 3), its
// agents' observations (agent_observation, one after another) to obs (count, width) and
// their slot errors to error (count, na), and its status (FM_STATUS) to status (count,).
// The copies are split over `threads` threads (each copy is stepped alone: no bit changes).
void fm_step_copies(int count, mjModel** m, mjData** d, fm_loop** c, const int* skip, int na,
                    const int* agent_order, const double* tau, int width, double* q, double* v, double* obs,
                    double* error, int* status, int threads, void (*mj_step)(const mjModel*, mjData*)) {
  if (threads > count) threads = count;
  if (threads < 1) threads = 1;
  copies_job jobs[threads];
  pthread_t ids[threads];
  int started[threads];
  for (int k = 0; k < threads; k++) {
    copies_job job = {m, d, c, skip, agent_order, tau, na, width, (int)((long)count * k / threads),
                      (int)((long)count * (k + 1) / threads), q, v, obs, error, status, mj_step};
    jobs[k] = job;
    started[k] = k > 0 && pthread_create(&ids[k], 0, copies_worker, &jobs[k]) == 0;
  }
  step_copy_range(&jobs[0]);
  for (int k = 1; k < threads; k++) {
    if (started[k]) pthread_join(ids[k], 0);
    else step_copy_range(&jobs[k]);  // no thread: here
  }
}

// formation_mj.rl.vector's first observation of a copy (no instant yet), as fm_step_copies
void fm_observe_copy(const mjData* d, const fm_loop* c, int na, const int* agent_order, double* q, double* v,
                     double* obs) {
  fm_state(d, c->n, c->qadr, c->dadr, q, v);
  observe_agents(c, na, agent_order, c->instant * c->period, q, v, obs, 0);
}

// MujocoPlant.advance with native forces, for laws whose loop runs in Python: n physics
// steps from the current state, checked after each (as fm_run). Returns a status;
// *done counts the steps taken; contacts counted in counters (count_contacts).
int fm_advance(mjModel* m, mjData* d, int n, int* done, long* counters, void (*mj_step)(const mjModel*, mjData*)) {
  for (*done = 0; *done < n;) {
    mj_step(m, d);
    ++*done;
    count_contacts(d, counters);
    int status = check_state(m, d);
    if (status) return status;
  }
  return FM_OK;
}

// The layout of the structs of fleet.h, for native/structs.py to check its ctypes mirrors
// against (a mismatch would corrupt memory silently): which = 0 fm_coeffs, 1 fm_forces,
// 2 fm_loop, 3 fm_record; field >= 0: that field's offset, -1: the size, -2: the number
// of fields.
#define FM_OFFSETS(type, LIST)                                 \
  {                                                            \
    static const long offsets[] = {LIST(FM_OFFSET_##type)};    \
    long count = sizeof(offsets) / sizeof(offsets[0]);         \
    if (field == -1) return sizeof(type);                      \
    if (field == -2) return count;                             \
    return field >= 0 && field < count ? offsets[field] : -1;  \
  }
#define FM_OFFSET_fm_coeffs(kind, name) offsetof(fm_coeffs, name),
#define FM_OFFSET_fm_forces(kind, name) offsetof(fm_forces, name),
#define FM_OFFSET_fm_loop(kind, name) offsetof(fm_loop, name),
#define FM_OFFSET_fm_record(kind, name) offsetof(fm_record, name),
#define FM_NAMES(LIST)                                             \
  {                                                                \
    static const char* names[] = {LIST(FM_NAME_OF)};               \
    long count = sizeof(names) / sizeof(names[0]);                 \
    return field >= 0 && field < count ? names[field] : (char*)0;  \
  }
#define FM_NAME_OF(kind, name) #name,
// The name of field `field` of struct `which`, NULL past the last.
const char* fm_layout_name(int which, int field) {
  switch (which) {
    case 0: FM_NAMES(FM_COEFFS_FIELDS)
    case 1: FM_NAMES(FM_FORCES_FIELDS)
    case 2: FM_NAMES(FM_LOOP_FIELDS)
    case 3: FM_NAMES(FM_RECORD_FIELDS)
    default: return (char*)0;
  }
}

long fm_layout(int which, int field) {
  switch (which) {
    case 0: FM_OFFSETS(fm_coeffs, FM_COEFFS_FIELDS)
    case 1: FM_OFFSETS(fm_forces, FM_FORCES_FIELDS)
    case 2: FM_OFFSETS(fm_loop, FM_LOOP_FIELDS)
    case 3: FM_OFFSETS(fm_record, FM_RECORD_FIELDS)
    default: return -1;
  }
}

// ---------------------------------------------------------------------------------------
// Probes: the internal functions above, exported so that tests/test_native_properties.py
// can compare each with its Python reference on random inputs (as mujoco's rollout test
// compares its fast path with a plain loop). Nothing else calls them.

void fm_probe_body_acceleration(const fm_coeffs* c, int i, const double v[3], double out[3]) {
  body_acceleration(c, i, v, out);
}

void fm_probe_jacobian(const fm_coeffs* c, int i, const double v[3], double J[9]) {
  body_acceleration_jacobian(c, i, v, J);
}

void fm_probe_disturbance(const fm_forces* f, double t, double* out) { disturbance(f, t, out); }
void fm_probe_sincos(const double* x, double* s, double* c, int n) { sincos_many(x, s, c, n); }

void fm_probe_targets(const fm_loop* c, double t, double out[5]) { targets(c, t, out); }

void fm_probe_broadcast(const fm_loop* c, int i, double heading, const double v[3], const double tau[2],
                        double msg[7]) {
  broadcast(c, i, heading, v, tau, msg);
}

// out: vx_bar, vy_bar, omega_bar, vx_bar_dot, vy_bar_dot, omega_bar_dot, active, residual; returns a status
int fm_probe_feasible_motion(const fm_loop* c, int i, double heading, const double vel[2], const double acc[2],
                             const double jerk[2], double out[8]) {
  int active = 0;
  int status = feasible_motion(c, i, heading, vel, acc, jerk, out, out + 2, out + 3, out + 5, &active, out + 7);
  out[6] = active;
  return status;
}

int fm_probe_network_step(fm_loop* c, double t, const double* q, const double* v, double* tau, double* z,
                          double* err, double* psi, unsigned char* low, double* res, double* detail) {
  return network_step(c, t, q, v, tau, z, err, psi, low, res, detail);
}

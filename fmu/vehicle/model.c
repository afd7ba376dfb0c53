/*
 * The seed's "simple car" (seed-algorithms.md C1, C2) as an FMU model.
 *
 * Rear-axle kinematic bicycle: x' = v cos(theta), y' = v sin(theta),
 * theta' = v tan(phi) / L, phi' = steering rate. With the inputs held over a
 * communication step, speed and steering angle are piecewise linear in time:
 * speed ramps towards clamp(v_cmd, 0, v_max) at min(a_max, mu g) up and at
 * mu g down (no reverse); the steering angle ramps at
 * clamp(steer_rate_cmd, +-steer_rate_max) and stops at +-phi_max. The step is
 * cut at every breakpoint (speed reached, steering limit reached, battery
 * empty). Where the steering angle is constant the pose follows an exact
 * circular arc of the distance travelled; where it changes, 5 ms sub-steps
 * integrate the heading with Simpson's rule and move along the arc of that
 * heading change. The pose therefore does not depend on the communication
 * step (the seed used explicit Euler with 0.1 s).
 *
 * Energy: dE = (mass |a| |v| + P0) dt, the lab's formula: no regeneration, and
 * braking draws like accelerating (the seed's code used the signed product,
 * which gave energy back when braking). When the battery is empty the car
 * brakes at mu g to a stop and stays stopped; energy stays at 0.
 * g defaults to 9.81 m/s2 (the seed used 9.8).
 *
 * Outputs a and power are averages over the last communication step, so that
 * energy(t) - energy(t + h) = power * h exactly.
 *
 * Built with COSIM_POSE_AT_CG (fmu/vehicle_cg/config.h) the same car reports
 * the pose of its centre of gravity, lr ahead of the rear axle, takes its
 * start pose there, and has parameters lf and lr (CG to front and rear axle,
 * L = lf + lr) instead of L: a stand-in for third-party FMUs whose pose is not
 * the rear axle's. The motion is the same; only the point reported moves.
 */
#include <math.h>
#include <stdio.h>

#include "mathutil.h"
#include "model.h"

#define STEER_SUBSTEP_S 0.005
#define MAX_SEGMENTS 16

const VariableInfo MODEL_VARIABLES[N_VARIABLES + 1] = {
    {"time", CAUSALITY_OUTPUT, 0.0},
    [VR_V_CMD] = {"v_cmd", CAUSALITY_INPUT, 0.0},
    [VR_STEER_RATE_CMD] = {"steer_rate_cmd", CAUSALITY_INPUT, 0.0},
    [VR_MU] = {"mu", CAUSALITY_INPUT, 0.7},
    [VR_X] = {"x", CAUSALITY_OUTPUT, 0.0},
    [VR_Y] = {"y", CAUSALITY_OUTPUT, 0.0},
    [VR_THETA] = {"theta", CAUSALITY_OUTPUT, 0.0},
    [VR_PHI] = {"phi", CAUSALITY_OUTPUT, 0.0},
    [VR_V] = {"v", CAUSALITY_OUTPUT, 0.0},
    [VR_A] = {"a", CAUSALITY_OUTPUT, 0.0},
    [VR_ENERGY] = {"energy", CAUSALITY_OUTPUT, 0.0},
    [VR_POWER] = {"power", CAUSALITY_OUTPUT, 0.0},
    [VR_X0] = {"x0", CAUSALITY_PARAMETER, 0.0},
    [VR_Y0] = {"y0", CAUSALITY_PARAMETER, 0.0},
    [VR_THETA0] = {"theta0", CAUSALITY_PARAMETER, 0.0},
    [VR_ENERGY0] = {"energy0", CAUSALITY_PARAMETER, 5e6},
#ifdef COSIM_POSE_AT_CG
    [VR_LF] = {"lf", CAUSALITY_PARAMETER, 1.1},
    [VR_LR] = {"lr", CAUSALITY_PARAMETER, 1.1},
#else
    [VR_L] = {"L", CAUSALITY_PARAMETER, 2.2},
#endif
    [VR_MASS] = {"mass", CAUSALITY_PARAMETER, 810.0},
    [VR_P0] = {"P0", CAUSALITY_PARAMETER, 1000.0},
    [VR_A_MAX] = {"a_max", CAUSALITY_PARAMETER, 3.3},
    [VR_V_MAX] = {"v_max", CAUSALITY_PARAMETER, 20.0 / 3.6},
    [VR_PHI_MAX] = {"phi_max", CAUSALITY_PARAMETER, PI / 4.0},
    [VR_STEER_RATE_MAX] = {"steer_rate_max", CAUSALITY_PARAMETER, 1.5},
    [VR_G] = {"g", CAUSALITY_PARAMETER, 9.81},
    [VR_V0] = {"v0", CAUSALITY_PARAMETER, 0.0},
    [VR_PHI0] = {"phi0", CAUSALITY_PARAMETER, 0.0},
};

#ifdef COSIM_POSE_AT_CG
#define WHEELBASE(p) ((p)[VR_LF] + (p)[VR_LR])
/* the reported point (the CG, lr ahead of the rear axle) from the rear axle */
static void rear_to_cg(const double *p, double theta, double *x, double *y) {
    *x += p[VR_LR] * cos(theta);
    *y += p[VR_LR] * sin(theta);
}
#else
#define WHEELBASE(p) ((p)[VR_L])
#endif

/* sin(u)/u, accurate near 0 */
static double sinc(double u) {
    if (fabs(u) < 1e-4) return 1.0 - u * u / 6.0;
    return sin(u) / u;
}

/* Move (x, y, theta) along an arc of length ds turning by dtheta. */
static void advance_arc(double *x, double *y, double *theta, double ds, double dtheta) {
    double chord = ds * sinc(0.5 * dtheta);
    double mid = *theta + 0.5 * dtheta;
    *x += chord * cos(mid);
    *y += chord * sin(mid);
    *theta += dtheta;
}

ModelStatus model_initialize(ModelData *m, char *msg, size_t n) {
    double *v = m->v;
    const char *bad = NULL;
#ifdef COSIM_POSE_AT_CG
    if (!(v[VR_LF] > 0 && v[VR_LR] > 0)) bad = "lf and lr (CG to the axles) must be > 0";
#else
    if (!(v[VR_L] > 0)) bad = "L (wheelbase) must be > 0";
#endif
    else if (!(v[VR_MASS] > 0)) bad = "mass must be > 0";
    else if (!(v[VR_P0] >= 0)) bad = "P0 (idle power) must be >= 0";
    else if (!(v[VR_A_MAX] > 0)) bad = "a_max must be > 0";
    else if (!(v[VR_V_MAX] > 0)) bad = "v_max must be > 0";
    else if (!(v[VR_PHI_MAX] > 0 && v[VR_PHI_MAX] < PI / 2)) bad = "phi_max must be in (0, pi/2)";
    else if (!(v[VR_STEER_RATE_MAX] > 0)) bad = "steer_rate_max must be > 0";
    else if (!(v[VR_G] > 0)) bad = "g must be > 0";
    else if (!(v[VR_ENERGY0] >= 0)) bad = "energy0 must be >= 0";
    else if (!(v[VR_V0] >= 0 && v[VR_V0] <= v[VR_V_MAX])) bad = "v0 must be in [0, v_max]";
    else if (!(fabs(v[VR_PHI0]) <= v[VR_PHI_MAX])) bad = "phi0 must be in [-phi_max, phi_max]";
    else if (!isfinite(v[VR_X0]) || !isfinite(v[VR_Y0]) || !isfinite(v[VR_THETA0]))
        bad = "x0, y0, theta0 must be finite";
    if (bad) {
        snprintf(msg, n, "invalid parameter: %s", bad);
        return MODEL_ERROR;
    }
    v[VR_X] = v[VR_X0];
    v[VR_Y] = v[VR_Y0];
    v[VR_THETA] = wrap_pi(v[VR_THETA0]);
#ifdef COSIM_POSE_AT_CG
    /* x0, y0 are the CG's: the rear axle is lr behind it */
    m->internal[INTERNAL_REAR_X] = v[VR_X0] - v[VR_LR] * cos(v[VR_THETA0]);
    m->internal[INTERNAL_REAR_Y] = v[VR_Y0] - v[VR_LR] * sin(v[VR_THETA0]);
#endif
    v[VR_PHI] = v[VR_PHI0];
    v[VR_V] = v[VR_V0];
    v[VR_A] = 0.0;
    v[VR_ENERGY] = v[VR_ENERGY0];
    v[VR_POWER] = 0.0;
    m->internal[INTERNAL_EMPTY] = (v[VR_ENERGY0] <= 0.0) ? 1.0 : 0.0;
    return MODEL_OK;
}

ModelStatus model_do_step(ModelData *m, double h, char *msg, size_t n,
                          ModelEventLog event_log, void *event_ctx) {
    double *p = m->v;
    const double L = WHEELBASE(p), mass = p[VR_MASS], P0 = p[VR_P0];
    const double phi_max = p[VR_PHI_MAX], mu = p[VR_MU];
    const double v_cmd_in = p[VR_V_CMD], rate_in = p[VR_STEER_RATE_CMD];

    if (!isfinite(v_cmd_in) || !isfinite(rate_in)) {
        snprintf(msg, n, "input v_cmd or steer_rate_cmd is not a finite number (v_cmd=%g, steer_rate_cmd=%g)",
                 v_cmd_in, rate_in);
        return MODEL_ERROR;
    }
    if (!(mu > 0.0 && mu <= 2.0)) {
        snprintf(msg, n, "input mu must be in (0, 2] (0.7 dry, 0.5 wet), got %g", mu);
        return MODEL_ERROR;
    }
    const double decel = mu * p[VR_G];
    const double accel = fmin(p[VR_A_MAX], decel);
    const double v_cmd = clamp(v_cmd_in, 0.0, p[VR_V_MAX]);
    const double rate_cmd = clamp(rate_in, -p[VR_STEER_RATE_MAX], p[VR_STEER_RATE_MAX]);

#ifdef COSIM_POSE_AT_CG
    double x = m->internal[INTERNAL_REAR_X], y = m->internal[INTERNAL_REAR_Y], theta = p[VR_THETA];
#else
    double x = p[VR_X], y = p[VR_Y], theta = p[VR_THETA];
#endif
    double phi = p[VR_PHI], v = p[VR_V], E = p[VR_ENERGY];
    int empty = m->internal[INTERNAL_EMPTY] != 0.0;
    const double v_start = v, E_start = E;
    double t_left = h;

    for (int seg_i = 0; seg_i < MAX_SEGMENTS && t_left > 0.0; seg_i++) {
        const double target = empty ? 0.0 : v_cmd;
        double acc = 0.0, t_v = INFINITY;
        if (v < target) { acc = accel; t_v = (target - v) / accel; }
        else if (v > target) { acc = -decel; t_v = (v - target) / decel; }
        double rate = 0.0, t_phi = INFINITY;
        if (rate_cmd > 0.0 && phi < phi_max) { rate = rate_cmd; t_phi = (phi_max - phi) / rate; }
        else if (rate_cmd < 0.0 && phi > -phi_max) { rate = rate_cmd; t_phi = (-phi_max - phi) / rate; }

        double seg = fmin(t_left, fmin(t_v, t_phi));
        int hits_v = (seg == t_v), hits_phi = (seg == t_phi), hits_empty = 0;

        /* energy drawn over the segment: mass |acc| (v t + acc t^2/2) + P0 t */
        double drawn = 0.0;
        if (!empty) {
            const double A = 0.5 * mass * fabs(acc) * acc, B = mass * fabs(acc) * v + P0;
            drawn = (A * seg + B) * seg;
            if (drawn >= E) {
                double t_e;
                if (fabs(A) * seg < 1e-12 * B) t_e = (B > 0.0) ? E / B : seg;
                else t_e = 2.0 * E / (B + sqrt(fmax(B * B + 4.0 * A * E, 0.0)));
                if (t_e < seg) { seg = t_e; hits_v = hits_phi = 0; }
                hits_empty = 1;
            }
        }

        /* pose over the segment (speed and steering linear in time) */
        const double ds = (v + 0.5 * acc * seg) * seg;
        if (rate == 0.0) {
            advance_arc(&x, &y, &theta, ds, ds * tan(phi) / L);
        } else {
            int k = (int)ceil(seg / STEER_SUBSTEP_S - 1e-9);
            if (k < 1) k = 1;
            const double hs = seg / k;
            double tan0 = tan(phi);
            for (int i = 0; i < k; i++) {
                const double t0 = i * hs;
                const double v0 = v + acc * t0, vm = v0 + 0.5 * acc * hs, v1 = v0 + acc * hs;
                const double ph0 = phi + rate * t0;
                const double tanm = tan(ph0 + 0.5 * rate * hs), tan1 = tan(ph0 + rate * hs);
                const double dth = (v0 * tan0 + 4.0 * vm * tanm + v1 * tan1) * hs / (6.0 * L);
                advance_arc(&x, &y, &theta, (v0 + 0.5 * acc * hs) * hs, dth);
                tan0 = tan1;
            }
        }

        v = hits_v ? target : fmax(v + acc * seg, 0.0);
        phi = hits_phi ? (rate > 0.0 ? phi_max : -phi_max) : clamp(phi + rate * seg, -phi_max, phi_max);
        if (!empty) {
            if (hits_empty) {
                E = 0.0;
                empty = 1;
                if (event_log) {
                    char ev[160];
                    snprintf(ev, sizeof ev, "battery empty at t=%.4f s: braking to a stop",
                             m->time + (h - t_left) + seg);
                    event_log(event_ctx, ev);
                }
            } else {
                E = fmax(E - drawn, 0.0);
            }
        }
        t_left -= seg;
    }
    if (t_left > 1e-12 * (h > 1.0 ? h : 1.0)) {
        snprintf(msg, n, "internal error: step of %g s not completed (%g s left)", h, t_left);
        return MODEL_ERROR;
    }

#ifdef COSIM_POSE_AT_CG
    m->internal[INTERNAL_REAR_X] = x;
    m->internal[INTERNAL_REAR_Y] = y;
    rear_to_cg(p, theta, &x, &y);
#endif
    p[VR_X] = x;
    p[VR_Y] = y;
    p[VR_THETA] = wrap_pi(theta);
    p[VR_PHI] = phi;
    p[VR_V] = v;
    p[VR_ENERGY] = E;
    p[VR_A] = (v - v_start) / h;
    p[VR_POWER] = (E_start - E) / h;
    m->internal[INTERNAL_EMPTY] = empty ? 1.0 : 0.0;
    return MODEL_OK;
}

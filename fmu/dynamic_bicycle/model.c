/*
 * A second, different car for swapping tests: a heavier vehicle modelled as a
 * dynamic bicycle (single-track) with linear tyre forces, saturated at the
 * friction limit mu Fz of each axle.
 *
 * States: centre-of-gravity position (X, Y), yaw psi, longitudinal speed vx,
 * lateral speed vy and yaw rate r (body frame), steering angle delta, energy.
 *   vy' = (Fyf cos(delta) + Fyr) / m - vx r
 *   r'  = (lf Fyf cos(delta) - lr Fyr) / Iz
 *   Fyf = Cf (delta - atan2(vy + lf r, vx)),  Fyr = -Cr atan2(vy - lr r, vx)
 * Longitudinal speed follows the request at max_accel up and friction * g
 * down, no reverse. The slip angles are singular at vx -> 0, so below
 * blend_speed_low the car is purely kinematic (vy, r from the steering angle)
 * and between blend_speed_low and blend_speed_high the pose uses a linear
 * blend of the dynamic and kinematic velocities.
 * RK4 with fixed internal steps (internal_step, default 2 ms; a communication
 * step is cut into equal sub-steps of at most that length).
 *
 * Energy and battery behaviour as the simple car: dE = (m |a| |v| + P0) dt,
 * no regeneration; an empty battery brakes the car to a stop for good.
 * Outputs are the rear-axle pose, like the simple car.
 */
#include <math.h>
#include <stdio.h>

#include "mathutil.h"
#include "model.h"


const VariableInfo MODEL_VARIABLES[N_VARIABLES + 1] = {
    {"time", CAUSALITY_OUTPUT, 0.0},
    [VR_SPEED_REQUEST] = {"speed_request", CAUSALITY_INPUT, 0.0},
    [VR_STEERING_RATE_REQUEST] = {"steering_rate_request", CAUSALITY_INPUT, 0.0},
    [VR_FRICTION] = {"friction", CAUSALITY_INPUT, 0.7},
    [VR_POS_X] = {"pos_x", CAUSALITY_OUTPUT, 0.0},
    [VR_POS_Y] = {"pos_y", CAUSALITY_OUTPUT, 0.0},
    [VR_YAW] = {"yaw", CAUSALITY_OUTPUT, 0.0},
    [VR_STEER_ANGLE] = {"steer_angle", CAUSALITY_OUTPUT, 0.0},
    [VR_SPEED] = {"speed", CAUSALITY_OUTPUT, 0.0},
    [VR_ACCEL] = {"accel", CAUSALITY_OUTPUT, 0.0},
    [VR_BATTERY_ENERGY] = {"battery_energy", CAUSALITY_OUTPUT, 0.0},
    [VR_BATTERY_POWER] = {"battery_power", CAUSALITY_OUTPUT, 0.0},
    [VR_YAW_RATE] = {"yaw_rate", CAUSALITY_OUTPUT, 0.0},
    [VR_LATERAL_SPEED] = {"lateral_speed", CAUSALITY_OUTPUT, 0.0},
    [VR_START_X] = {"start_x", CAUSALITY_PARAMETER, 0.0},
    [VR_START_Y] = {"start_y", CAUSALITY_PARAMETER, 0.0},
    [VR_START_YAW] = {"start_yaw", CAUSALITY_PARAMETER, 0.0},
    [VR_BATTERY_CAPACITY] = {"battery_capacity", CAUSALITY_PARAMETER, 2e6},
    [VR_WHEELBASE] = {"wheelbase", CAUSALITY_PARAMETER, 2.7},
    [VR_VEHICLE_MASS] = {"vehicle_mass", CAUSALITY_PARAMETER, 1500.0},
    [VR_IDLE_POWER] = {"idle_power", CAUSALITY_PARAMETER, 1500.0},
    [VR_MAX_ACCEL] = {"max_accel", CAUSALITY_PARAMETER, 2.5},
    [VR_MAX_SPEED] = {"max_speed", CAUSALITY_PARAMETER, 50.0 / 3.6},
    [VR_MAX_STEER] = {"max_steer", CAUSALITY_PARAMETER, 0.6},
    [VR_MAX_STEER_RATE] = {"max_steer_rate", CAUSALITY_PARAMETER, 1.0},
    [VR_GRAVITY] = {"gravity", CAUSALITY_PARAMETER, 9.81},
    [VR_START_SPEED] = {"start_speed", CAUSALITY_PARAMETER, 0.0},
    [VR_CG_TO_REAR] = {"cg_to_rear", CAUSALITY_PARAMETER, 1.35},
    [VR_YAW_INERTIA] = {"yaw_inertia", CAUSALITY_PARAMETER, 2500.0},
    [VR_CORNERING_FRONT] = {"cornering_stiffness_front", CAUSALITY_PARAMETER, 90000.0},
    [VR_CORNERING_REAR] = {"cornering_stiffness_rear", CAUSALITY_PARAMETER, 100000.0},
    [VR_BLEND_LOW] = {"blend_speed_low", CAUSALITY_PARAMETER, 1.0},
    [VR_BLEND_HIGH] = {"blend_speed_high", CAUSALITY_PARAMETER, 3.0},
    [VR_INTERNAL_STEP] = {"internal_step", CAUSALITY_PARAMETER, 0.002},
};

/* Everything the derivative needs during one sub-step. */
typedef struct {
    double vx0, ax, delta0, rate, w;
    double L, lf, lr, m, Iz, Cf, Cr, Fyf_max, Fyr_max;
} SubStep;

/* s = (X, Y, psi, vy, r); ds = d/dt s at time t into the sub-step. The pose moves with the
 * blend of the dynamic (vy, r) and the kinematic velocities. */
static void derivative(const SubStep *k, double t, const double s[5], double ds[5]) {
    const double vx = k->vx0 + k->ax * t;
    const double delta = k->delta0 + k->rate * t;
    const double tan_d = tan(delta);
    const double vy_kin = vx * k->lr * tan_d / k->L, r_kin = vx * tan_d / k->L;
    const double vy = k->w * s[3] + (1.0 - k->w) * vy_kin;
    const double r = k->w * s[4] + (1.0 - k->w) * r_kin;
    const double c = cos(s[2]), sn = sin(s[2]);
    ds[0] = vx * c - vy * sn;
    ds[1] = vx * sn + vy * c;
    ds[2] = r;
    if (k->w > 0.0 && vx > 1e-6) {
        const double alpha_f = delta - atan2(s[3] + k->lf * s[4], vx);
        const double alpha_r = -atan2(s[3] - k->lr * s[4], vx);
        const double Fyf = clamp(k->Cf * alpha_f, -k->Fyf_max, k->Fyf_max);
        const double Fyr = clamp(k->Cr * alpha_r, -k->Fyr_max, k->Fyr_max);
        const double cd = cos(delta);
        ds[3] = (Fyf * cd + Fyr) / k->m - vx * s[4];
        ds[4] = (k->lf * Fyf * cd - k->lr * Fyr) / k->Iz;
    } else {
        ds[3] = 0.0;
        ds[4] = 0.0;
    }
}

static void write_outputs(ModelData *m, double psi) {
    double *p = m->v;
    const double lr = p[VR_CG_TO_REAR];
    p[VR_POS_X] = m->internal[INTERNAL_CG_X] - lr * cos(psi);
    p[VR_POS_Y] = m->internal[INTERNAL_CG_Y] - lr * sin(psi);
    p[VR_YAW] = wrap_pi(psi);
}

ModelStatus model_initialize(ModelData *m, char *msg, size_t n) {
    double *p = m->v;
    const char *bad = NULL;
    if (!(p[VR_WHEELBASE] > 0)) bad = "wheelbase must be > 0";
    else if (!(p[VR_CG_TO_REAR] > 0 && p[VR_CG_TO_REAR] < p[VR_WHEELBASE])) bad = "cg_to_rear must be in (0, wheelbase)";
    else if (!(p[VR_VEHICLE_MASS] > 0)) bad = "vehicle_mass must be > 0";
    else if (!(p[VR_YAW_INERTIA] > 0)) bad = "yaw_inertia must be > 0";
    else if (!(p[VR_CORNERING_FRONT] > 0 && p[VR_CORNERING_REAR] > 0)) bad = "cornering stiffnesses must be > 0";
    else if (!(p[VR_IDLE_POWER] >= 0)) bad = "idle_power must be >= 0";
    else if (!(p[VR_MAX_ACCEL] > 0)) bad = "max_accel must be > 0";
    else if (!(p[VR_MAX_SPEED] > 0)) bad = "max_speed must be > 0";
    else if (!(p[VR_MAX_STEER] > 0 && p[VR_MAX_STEER] < PI / 2)) bad = "max_steer must be in (0, pi/2)";
    else if (!(p[VR_MAX_STEER_RATE] > 0)) bad = "max_steer_rate must be > 0";
    else if (!(p[VR_GRAVITY] > 0)) bad = "gravity must be > 0";
    else if (!(p[VR_BATTERY_CAPACITY] >= 0)) bad = "battery_capacity must be >= 0";
    else if (!(p[VR_START_SPEED] >= 0 && p[VR_START_SPEED] <= p[VR_MAX_SPEED])) bad = "start_speed must be in [0, max_speed]";
    else if (!(p[VR_BLEND_LOW] > 0 && p[VR_BLEND_HIGH] > p[VR_BLEND_LOW])) bad = "need 0 < blend_speed_low < blend_speed_high";
    else if (!(p[VR_INTERNAL_STEP] > 0 && p[VR_INTERNAL_STEP] <= 0.05)) bad = "internal_step must be in (0, 0.05] s";
    else if (!isfinite(p[VR_START_X]) || !isfinite(p[VR_START_Y]) || !isfinite(p[VR_START_YAW]))
        bad = "start_x, start_y, start_yaw must be finite";
    if (bad) {
        snprintf(msg, n, "invalid parameter: %s", bad);
        return MODEL_ERROR;
    }
    const double psi = p[VR_START_YAW], lr = p[VR_CG_TO_REAR];
    m->internal[INTERNAL_CG_X] = p[VR_START_X] + lr * cos(psi);
    m->internal[INTERNAL_CG_Y] = p[VR_START_Y] + lr * sin(psi);
    m->internal[INTERNAL_EMPTY] = p[VR_BATTERY_CAPACITY] <= 0.0 ? 1.0 : 0.0;
    write_outputs(m, psi);
    p[VR_STEER_ANGLE] = 0.0;
    p[VR_SPEED] = p[VR_START_SPEED];
    p[VR_ACCEL] = 0.0;
    p[VR_BATTERY_ENERGY] = p[VR_BATTERY_CAPACITY];
    p[VR_BATTERY_POWER] = 0.0;
    p[VR_YAW_RATE] = 0.0;
    p[VR_LATERAL_SPEED] = 0.0;
    return MODEL_OK;
}

ModelStatus model_do_step(ModelData *m, double h, char *msg, size_t n,
                          ModelEventLog event_log, void *event_ctx) {
    double *p = m->v;
    const double request = p[VR_SPEED_REQUEST], rate_request = p[VR_STEERING_RATE_REQUEST], mu = p[VR_FRICTION];
    if (!isfinite(request) || !isfinite(rate_request)) {
        snprintf(msg, n, "input speed_request or steering_rate_request is not a finite number");
        return MODEL_ERROR;
    }
    if (!(mu > 0.0 && mu <= 2.0)) {
        snprintf(msg, n, "input friction must be in (0, 2], got %g", mu);
        return MODEL_ERROR;
    }
    const double L = p[VR_WHEELBASE], lr = p[VR_CG_TO_REAR], mass = p[VR_VEHICLE_MASS], g = p[VR_GRAVITY];
    const double steer_max = p[VR_MAX_STEER], P0 = p[VR_IDLE_POWER];
    const double decel = mu * g, accel = fmin(p[VR_MAX_ACCEL], decel);
    const double v_request = clamp(request, 0.0, p[VR_MAX_SPEED]);
    const double rate_cmd = clamp(rate_request, -p[VR_MAX_STEER_RATE], p[VR_MAX_STEER_RATE]);
    const double lo = p[VR_BLEND_LOW], hi = p[VR_BLEND_HIGH];

    SubStep k;
    k.L = L; k.lr = lr; k.lf = L - lr; k.m = mass; k.Iz = p[VR_YAW_INERTIA];
    k.Cf = p[VR_CORNERING_FRONT]; k.Cr = p[VR_CORNERING_REAR];
    k.Fyf_max = mu * mass * g * lr / L;   /* static front axle load share */
    k.Fyr_max = mu * mass * g * k.lf / L;

    int steps = (int)ceil(h / p[VR_INTERNAL_STEP] - 1e-9);
    if (steps < 1) steps = 1;
    const double hs = h / steps;

    double s[5] = {m->internal[INTERNAL_CG_X], m->internal[INTERNAL_CG_Y], m->v[VR_YAW], p[VR_LATERAL_SPEED],
                   p[VR_YAW_RATE]};
    double vx = p[VR_SPEED], delta = p[VR_STEER_ANGLE], E = p[VR_BATTERY_ENERGY];
    int empty = m->internal[INTERNAL_EMPTY] != 0.0;
    const double vx_start = vx, E_start = E;

    for (int i = 0; i < steps; i++) {
        const double target = empty ? 0.0 : v_request;
        double ax = 0.0;
        if (vx < target) ax = fmin(accel, (target - vx) / hs);
        else if (vx > target) ax = -fmin(decel, (vx - target) / hs);
        k.vx0 = vx;
        k.ax = ax;
        k.delta0 = delta;
        k.rate = clamp(rate_cmd, (-steer_max - delta) / hs, (steer_max - delta) / hs);
        k.w = clamp((vx - lo) / (hi - lo), 0.0, 1.0);

        double k1[5], k2[5], k3[5], k4[5], tmp[5];
        derivative(&k, 0.0, s, k1);
        for (int j = 0; j < 5; j++) tmp[j] = s[j] + 0.5 * hs * k1[j];
        derivative(&k, 0.5 * hs, tmp, k2);
        for (int j = 0; j < 5; j++) tmp[j] = s[j] + 0.5 * hs * k2[j];
        derivative(&k, 0.5 * hs, tmp, k3);
        for (int j = 0; j < 5; j++) tmp[j] = s[j] + hs * k3[j];
        derivative(&k, hs, tmp, k4);
        for (int j = 0; j < 5; j++) s[j] += hs * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]) / 6.0;

        const double vx_new = (ax != 0.0 && fabs(vx + ax * hs - target) < 1e-12) ? target : fmax(vx + ax * hs, 0.0);
        delta = clamp(delta + k.rate * hs, -steer_max, steer_max);
        if (!empty) {
            E -= (mass * fabs(ax) * 0.5 * (vx + vx_new) + P0) * hs;
            if (E <= 0.0) {
                E = 0.0;
                empty = 1;
                if (event_log) {
                    char ev[160];
                    snprintf(ev, sizeof ev, "battery empty at t=%.4f s: braking to a stop", m->time + (i + 1) * hs);
                    event_log(event_ctx, ev);
                }
            }
        }
        vx = vx_new;
        /* purely kinematic: the dynamic states follow the kinematic ones, so that the
           dynamic model starts from a consistent state when the speed rises */
        const double w_end = clamp((vx - lo) / (hi - lo), 0.0, 1.0);
        if (w_end == 0.0) {
            s[3] = vx * lr * tan(delta) / L;
            s[4] = vx * tan(delta) / L;
        }
    }
    m->internal[INTERNAL_CG_X] = s[0];
    m->internal[INTERNAL_CG_Y] = s[1];
    m->internal[INTERNAL_EMPTY] = empty ? 1.0 : 0.0;
    write_outputs(m, s[2]);
    p[VR_STEER_ANGLE] = delta;
    p[VR_SPEED] = vx;
    p[VR_ACCEL] = (vx - vx_start) / h;
    p[VR_BATTERY_ENERGY] = E;
    p[VR_BATTERY_POWER] = (E_start - E) / h;
    /* the dynamic states (equal to the kinematic ones below blend_speed_low) */
    p[VR_LATERAL_SPEED] = s[3];
    p[VR_YAW_RATE] = s[4];
    return MODEL_OK;
}

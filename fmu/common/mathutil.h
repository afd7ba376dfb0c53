/* Small numeric helpers shared by the models. */
#ifndef COSIM_FMU_MATHUTIL_H
#define COSIM_FMU_MATHUTIL_H

#include <math.h>

#define PI 3.14159265358979323846

/* Wrap an angle to (-pi, pi]. */
static double wrap_pi(double a) {
    double w = remainder(a, 2.0 * PI);  /* [-pi, pi] */
    return (w <= -PI) ? w + 2.0 * PI : w;
}

static double clamp(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

#endif

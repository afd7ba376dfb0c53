/* The seed's simple car: rear-axle kinematic bicycle with energy (see model.c). */
#ifndef COSIM_VEHICLE_CONFIG_H
#define COSIM_VEHICLE_CONFIG_H

#define MODEL_IDENTIFIER vehicle
#define MODEL_IDENTIFIER_STRING "vehicle"
#define INSTANTIATION_TOKEN "{5b0c7e2a-8f3d-4c61-9a57-1d2e6f4b8c90}"

/* value references */
enum {
    VR_V_CMD = 1, VR_STEER_RATE_CMD, VR_MU,
    VR_X, VR_Y, VR_THETA, VR_PHI, VR_V, VR_A, VR_ENERGY, VR_POWER,
    VR_X0, VR_Y0, VR_THETA0, VR_ENERGY0, VR_L, VR_MASS, VR_P0, VR_A_MAX,
    VR_V_MAX, VR_PHI_MAX, VR_STEER_RATE_MAX, VR_G, VR_V0, VR_PHI0,
    VR_COUNT
};
#define N_VARIABLES (VR_COUNT - 1)

/* internal[0]: 1 once the battery is empty */
#define N_INTERNAL 1
#define INTERNAL_EMPTY 0

#endif

/* The simple car (fmu/vehicle/model.c, built with this config) reporting the pose of its centre of
 * gravity instead of its rear axle, with the wheelbase given as two parameters (lf, lr) and no single
 * L: the kind of third-party FMU whose pose point the scenario must state ([vehicle] pose_offset_m). */
#ifndef COSIM_VEHICLE_CG_CONFIG_H
#define COSIM_VEHICLE_CG_CONFIG_H

#define COSIM_POSE_AT_CG 1
#define MODEL_IDENTIFIER vehicle_cg
#define MODEL_IDENTIFIER_STRING "vehicle_cg"
#define INSTANTIATION_TOKEN "{9d4e2b71-3a6c-4f08-b5e2-7c1a9f3d6e84}"

/* value references: as the simple car's, with lf and lr where L was (and after it) */
enum {
    VR_V_CMD = 1, VR_STEER_RATE_CMD, VR_MU,
    VR_X, VR_Y, VR_THETA, VR_PHI, VR_V, VR_A, VR_ENERGY, VR_POWER,
    VR_X0, VR_Y0, VR_THETA0, VR_ENERGY0, VR_LF, VR_MASS, VR_P0, VR_A_MAX,
    VR_V_MAX, VR_PHI_MAX, VR_STEER_RATE_MAX, VR_G, VR_V0, VR_PHI0, VR_LR,
    VR_COUNT
};
#define N_VARIABLES (VR_COUNT - 1)

/* internal[0]: 1 once the battery is empty; internal[1..2]: the rear axle (the state integrated) */
#define N_INTERNAL 3
#define INTERNAL_EMPTY 0
#define INTERNAL_REAR_X 1
#define INTERNAL_REAR_Y 2

#endif

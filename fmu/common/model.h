/*
 * The interface between one vehicle model (fmu/<model>/model.c) and the
 * generic FMI 2.0 / FMI 3.0 Co-Simulation wrappers (fmu/common/fmi2.c,
 * fmu/common/fmi3.c). It follows the layout of the Modelica Association's
 * Reference FMUs: one model file, one thin wrapper per FMI version.
 *
 * Every model variable is a double addressed by its value reference
 * (1..N_VARIABLES; 0 is the independent variable "time"). The model's
 * config.h defines MODEL_IDENTIFIER, INSTANTIATION_TOKEN, N_VARIABLES and
 * N_INTERNAL (extra doubles of internal state, e.g. flags).
 */
#ifndef COSIM_FMU_MODEL_H
#define COSIM_FMU_MODEL_H

#include <stddef.h>
#include "config.h"

typedef enum {
    CAUSALITY_PARAMETER = 0,  /* fixed: settable only before the end of initialization */
    CAUSALITY_INPUT = 1,      /* settable at any time after instantiation */
    CAUSALITY_OUTPUT = 2      /* computed by the model, never settable */
} Causality;

typedef struct {
    const char *name;
    Causality causality;
    double start;  /* start value of parameters and inputs (outputs: ignored) */
} VariableInfo;

/* The model's whole state: what fmiGetFMUstate copies. */
typedef struct {
    double time;
    double v[N_VARIABLES + 1];   /* v[vr]; v[0] mirrors time */
    double internal[N_INTERNAL > 0 ? N_INTERNAL : 1];
} ModelData;

/* Result of a model call; a message is written to msg when not MODEL_OK. */
typedef enum { MODEL_OK = 0, MODEL_WARNING = 1, MODEL_ERROR = 2 } ModelStatus;

/* Optional event log (only delivered when the importer turned logging on). */
typedef void (*ModelEventLog)(void *ctx, const char *message);

/* Variable table, indexed by value reference (entry 0 unused). */
extern const VariableInfo MODEL_VARIABLES[N_VARIABLES + 1];

/* Compute the outputs and internal state from the parameters (initial state). */
ModelStatus model_initialize(ModelData *m, char *msg, size_t msg_size);

/* Advance the model by h seconds with the inputs held constant. */
ModelStatus model_do_step(ModelData *m, double h, char *msg, size_t msg_size,
                          ModelEventLog event_log, void *event_ctx);

#endif

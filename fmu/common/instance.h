/*
 * State machine and bookkeeping shared by the FMI 2 and FMI 3 wrappers:
 * one Instance per fmiInstantiate, holding the model data, the mode, the
 * importer's logger and the last error message.
 */
#ifndef COSIM_FMU_INSTANCE_H
#define COSIM_FMU_INSTANCE_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION = 2,
    MODE_STEP = 4,
    MODE_TERMINATED = 8,
    MODE_ERROR = 16
} Mode;

/* level: 0 info (event), 1 warning, 2 error */
typedef void (*InstanceLog)(void *instance, int level, const char *category, const char *message);

typedef struct {
    char *name;
    Mode mode;
    int logging_on;
    ModelData data;
    InstanceLog log;   /* the wrapper's adapter to the importer's callback */
    void *env;         /* the importer's environment pointer (FMI 2: callbacks) */
    void *importer_logger;
} Instance;

/* Size of a serialized FMU state (magic + mode + model data). */
#define STATE_MAGIC 0x43534D56u  /* "CSMV" */
typedef struct {
    unsigned int magic;
    unsigned int size;
    int mode;
    ModelData data;
} SavedState;

static void instance_logf(Instance *inst, int level, const char *category, const char *fmt, ...) {
    if (!inst || !inst->log) return;
    if (level == 0 && !inst->logging_on) return;  /* events only when asked for */
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    for (char *c = buf; *c; c++)
        if (*c == '%') *c = ' ';  /* the FMI 2 logger treats the message as a format */
    inst->log(inst, level, category, buf);
}

static void instance_event_log(void *ctx, const char *message) {
    instance_logf((Instance *)ctx, 0, "logEvents", "%s", message);
}

/* Check that function `fn` may be called in the current mode; log an error if not. */
static int instance_allowed(Instance *inst, const char *fn, int allowed_modes) {
    if (!inst) return 0;
    if (inst->mode & allowed_modes) return 1;
    static const char *names[] = {"", "instantiated", "initialization", "", "step", "", "", "", "terminated"};
    const char *mode_name = inst->mode == MODE_ERROR ? "error" : names[inst->mode < 9 ? inst->mode : 0];
    instance_logf(inst, 2, "logStatusError", "%s must not be called in %s mode", fn, mode_name);
    return 0;
}

static void instance_set_start_values(Instance *inst) {
    memset(&inst->data, 0, sizeof inst->data);
    for (int vr = 1; vr <= N_VARIABLES; vr++) inst->data.v[vr] = MODEL_VARIABLES[vr].start;
}

static int instance_initialize(Instance *inst) {
    char msg[256] = "";
    if (model_initialize(&inst->data, msg, sizeof msg) != MODEL_OK) {
        instance_logf(inst, 2, "logStatusError", "%s", msg);
        return 0;
    }
    return 1;
}

/* Set one real variable, enforcing causality and mode; 1 on success. */
static int instance_set_real(Instance *inst, unsigned int vr, double value) {
    if (vr < 1 || vr > N_VARIABLES) {
        instance_logf(inst, 2, "logStatusError", "set: unknown value reference %u", vr);
        return 0;
    }
    const VariableInfo *info = &MODEL_VARIABLES[vr];
    if (info->causality == CAUSALITY_OUTPUT) {
        instance_logf(inst, 2, "logStatusError", "set: %s is an output and cannot be set", info->name);
        return 0;
    }
    if (info->causality == CAUSALITY_PARAMETER &&
        !(inst->mode & (MODE_INSTANTIATED | MODE_INITIALIZATION))) {
        instance_logf(inst, 2, "logStatusError",
                      "set: parameter %s can only be set before the end of initialization", info->name);
        return 0;
    }
    inst->data.v[vr] = value;
    return 1;
}

static int instance_get_real(Instance *inst, unsigned int vr, double *value) {
    if (vr > N_VARIABLES) {
        instance_logf(inst, 2, "logStatusError", "get: unknown value reference %u", vr);
        return 0;
    }
    *value = (vr == 0) ? inst->data.time : inst->data.v[vr];
    return 1;
}

/* Status of a step: 0 OK, 1 warning, 2 error (mode becomes error). */
static int instance_do_step(Instance *inst, double t, double h) {
    double tol = 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    if (!(h > 0.0) || !isfinite(h)) {
        instance_logf(inst, 2, "logStatusError", "doStep: communication step size must be > 0, got %g", h);
        return 2;
    }
    if (fabs(t - inst->data.time) > tol) {
        instance_logf(inst, 2, "logStatusError",
                      "doStep: currentCommunicationPoint %.9g does not match the FMU time %.9g", t,
                      inst->data.time);
        return 2;
    }
    char msg[256] = "";
    ModelStatus s = model_do_step(&inst->data, h, msg, sizeof msg, instance_event_log, inst);
    if (s == MODEL_ERROR) {
        instance_logf(inst, 2, "logStatusError", "doStep at t=%.6g s: %s", t, msg);
        inst->mode = MODE_ERROR;
        return 2;
    }
    inst->data.time = t + h;
    inst->data.v[0] = inst->data.time;
    if (s == MODEL_WARNING) {
        instance_logf(inst, 1, "logStatusWarning", "doStep at t=%.6g s: %s", t, msg);
        return 1;
    }
    return 0;
}

/* ---- FMU state (fmiGetFMUstate & co): a copy of the mode and the model data ---- */

/* Save into *state (allocated when NULL); 1 on success. */
static int instance_save_state(Instance *inst, void **state) {
    if (!state) return 0;
    SavedState *s = (SavedState *)(*state ? *state : calloc(1, sizeof(SavedState)));
    if (!s) return 0;
    s->magic = STATE_MAGIC;
    s->size = (unsigned int)sizeof(SavedState);
    s->mode = (int)inst->mode;
    s->data = inst->data;
    *state = s;
    return 1;
}

static int instance_is_state(const SavedState *s) {
    return s && s->magic == STATE_MAGIC && s->size == sizeof(SavedState);
}

static int instance_restore_state(Instance *inst, const char *fn, const void *state) {
    const SavedState *s = (const SavedState *)state;
    if (!instance_is_state(s)) {
        instance_logf(inst, 2, "logStatusError", "%s: not a state of this FMU", fn);
        return 0;
    }
    inst->mode = (Mode)s->mode;
    inst->data = s->data;
    return 1;
}

static void instance_free_state(void **state) {
    if (state && *state) { free(*state); *state = NULL; }
}

static int instance_serialize_state(Instance *inst, const char *fn, const void *state, void *bytes, size_t size) {
    if (!instance_is_state((const SavedState *)state) || !bytes || size < sizeof(SavedState)) {
        instance_logf(inst, 2, "logStatusError", "%s: not a state of this FMU, or the buffer is too small", fn);
        return 0;
    }
    memcpy(bytes, state, sizeof(SavedState));
    return 1;
}

static int instance_deserialize_state(Instance *inst, const char *fn, const void *bytes, size_t size, void **state) {
    SavedState tmp;
    if (!bytes || !state || size != sizeof(SavedState)) {
        instance_logf(inst, 2, "logStatusError", "%s: %zu bytes is not a serialized state of this FMU", fn, size);
        return 0;
    }
    memcpy(&tmp, bytes, sizeof tmp);
    if (!instance_is_state(&tmp)) {
        instance_logf(inst, 2, "logStatusError", "%s: not a serialized state of this FMU", fn);
        return 0;
    }
    SavedState *s = (SavedState *)(*state ? *state : malloc(sizeof(SavedState)));
    if (!s) return 0;
    *s = tmp;
    *state = s;
    return 1;
}

#endif

/* One FMU instance: its data, the FMI call-sequence state machine, logging and value access. */
#ifndef SR800_INSTANCE_H
#define SR800_INSTANCE_H

#include <stdint.h>

#include "fmi2_api.h"
#include "sr800_integrator.h"

/* FMI 2.0 states of an instance, as bits so a function can name the states it allows. */
typedef enum {
    SR800_ST_INSTANTIATED = 1 << 0,
    SR800_ST_INIT = 1 << 1,
    SR800_ST_STEP_COMPLETE = 1 << 2,  /* co-simulation */
    SR800_ST_STEP_FAILED = 1 << 3,    /* co-simulation, after a discarded step */
    SR800_ST_EVENT = 1 << 4,          /* model exchange */
    SR800_ST_CONTINUOUS = 1 << 5,     /* model exchange */
    SR800_ST_TERMINATED = 1 << 6,
    SR800_ST_ERROR = 1 << 7
} Sr800MachineState;

#define SR800_ST_ANY 0xff
#define SR800_ST_RUNNING (SR800_ST_STEP_COMPLETE | SR800_ST_STEP_FAILED | SR800_ST_EVENT | \
                          SR800_ST_CONTINUOUS)

#define SR800_STATE_MAGIC 0x53523853u /* "SR8S" */
#define SR800_STATE_VERSION 1u

/* Everything an FMU state snapshot holds; serialised byte for byte behind its header. */
typedef struct {
    uint32_t magic;
    uint32_t version;
    uint64_t size;
    uint32_t num_variables;
    int32_t machine_state;
    double v[SR800_NUM_VARIABLES];     /* parameters, inputs; states live in hybrid.x */
    Sr800HybridState hybrid;
    double last_successful_time;
} Sr800Core;

enum { SR800_LOG_EVENTS = 1, SR800_LOG_WARNING = 2, SR800_LOG_DISCARD = 4, SR800_LOG_ERROR = 8 };

typedef struct {
    Sr800Core core;
    fmi2Type type;
    char *name;
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment environment;
    int logging_on;
    unsigned categories;
} Sr800Instance;

/* Log a formatted message; errors and discards are always passed to the logger. */
void sr800_log(const Sr800Instance *c, fmi2Status status, unsigned category, const char *fmt,
               ...)
#if defined(__MINGW32__)
    /* the win64 build uses MinGW's C99 printf family (__USE_MINGW_ANSI_STDIO), not msvcrt's */
    __attribute__((format(gnu_printf, 4, 5)))
#elif defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* fmi2Error with one log line unless `c` is in one of `allowed`. */
fmi2Status sr800_check_state(Sr800Instance *c, const char *function, unsigned allowed);

/* fmi2Error with one log line unless `c` is of interface `type` and in one of `allowed`. */
fmi2Status sr800_check_interface(Sr800Instance *c, const char *function, fmi2Type type,
                                 unsigned allowed);

/* Move `c` to state `to` when it is in one of `allowed`; else fmi2Error with one log line. */
fmi2Status sr800_transition(Sr800Instance *c, const char *function, unsigned allowed,
                            Sr800MachineState to);

/* fmi2Error with one log line when an array argument is NULL but n > 0. */
fmi2Status sr800_check_array(const Sr800Instance *c, const char *function, const char *arg,
                             const void *p, size_t n);

const char *sr800_state_name(unsigned state);

/* The value of any real variable now (outputs and derivatives are computed). */
fmi2Status sr800_get_value(Sr800Instance *c, fmi2ValueReference vr, double *value);

/* Log why the hybrid integrator or a model evaluation failed. */
void sr800_log_failure(const Sr800Instance *c, fmi2Status status, const char *what,
                       Sr800Result res);

/* Event hook for the integrator that logs switches under logEvents. */
Sr800EventSink sr800_event_sink(Sr800Instance *c);

#endif

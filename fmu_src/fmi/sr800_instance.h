/* One FMU instance, independent of the FMI version: its data, the call-sequence state
 * machine, logging, value access, snapshots, co-simulation and model-exchange logic.
 * A version layer (fmi2_functions.c) only converts its types and calls these functions. */
#ifndef SR800_INSTANCE_H
#define SR800_INSTANCE_H

#include <stddef.h>
#include <stdint.h>

#include "sr800_integrator.h"

/* Status of a call, in the order FMI 2.0 and 3.0 both use (OK .. Fatal). */
typedef enum {
    SR800_STATUS_OK,
    SR800_STATUS_WARNING,
    SR800_STATUS_DISCARD,
    SR800_STATUS_ERROR,
    SR800_STATUS_FATAL
} Sr800Status;

typedef enum { SR800_MODEL_EXCHANGE, SR800_CO_SIMULATION } Sr800Interface;

/* States of an instance, as bits so a function can name the states it allows. */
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

#define SR800_ST_ANY 0xffu
#define SR800_ST_RUNNING (SR800_ST_STEP_COMPLETE | SR800_ST_STEP_FAILED | SR800_ST_EVENT | \
                          SR800_ST_CONTINUOUS)
/* Where the functions the FMI 2.0 state tables allow in the error state may be called:
 * the get functions (for debugging), FMU state functions, reset, logging, free. */
#define SR800_ST_GETTERS (SR800_ST_INIT | SR800_ST_RUNNING | SR800_ST_TERMINATED | \
                          SR800_ST_ERROR)
#define SR800_ST_NOT_ERROR (SR800_ST_ANY & ~(unsigned)SR800_ST_ERROR)

#define SR800_STATE_MAGIC 0x53523853u /* "SR8S" */
#define SR800_STATE_VERSION 2u

/* Everything an FMU state snapshot holds; serialised byte for byte behind its header. */
typedef struct {
    uint32_t magic;
    uint32_t version;
    uint64_t size;
    uint32_t num_variables;
    int32_t machine_state;
    int32_t interface;                 /* Sr800Interface the snapshot was taken from */
    double v[SR800_NUM_VARIABLES];     /* parameters, inputs; states live in hybrid.x */
    Sr800HybridState hybrid;
    double last_successful_time;
} Sr800Core;

/* Log categories, as bits. */
enum { SR800_LOG_EVENTS = 1, SR800_LOG_WARNING = 2, SR800_LOG_DISCARD = 4, SR800_LOG_ERROR = 8 };
#define SR800_LOG_ALL 0xfu

struct Sr800Instance;

/* Hands one finished log line to the host, in the version's own way. */
typedef void (*Sr800Emit)(const struct Sr800Instance *c, Sr800Status status,
                          const char *category, const char *message);

typedef struct Sr800Instance {
    Sr800Core core;
    Sr800Interface interface;
    const char *name;
    Sr800Emit emit;                          /* NULL: no logging */
    void *(*allocate)(size_t count, size_t size);
    void (*release)(void *p);
    int logging_on;
    unsigned categories;
} Sr800Instance;

/* Event information after a discrete-state update (model exchange). */
typedef struct {
    int discrete_states_needed;
    int terminate;
    int nominals_changed;
    int values_changed;
    int next_event_time_defined;
    double next_event_time;
} Sr800EventInfo;

/* --- instance, logging and the call-sequence state machine (sr800_instance.c) --- */

/* Fill a zeroed instance: start values, state Instantiated. */
void sr800_instance_setup(Sr800Instance *c, Sr800Interface interface, const char *name,
                          int logging_on);

/* The outcome of a call: an error (or worse) puts the instance in the error state, where
 * only what SR800_ST_GETTERS and the FMU-state functions allow is accepted.  A version
 * layer passes the status of every call through this. */
Sr800Status sr800_outcome(Sr800Instance *c, Sr800Status status);

/* x in the fewest digits (up to 17) that read back as x: "1e-12", not "9.99...e-13". */
void sr800_format_real(char out[32], double x);

/* Log a formatted message; errors and discards are always passed to the host. */
void sr800_log(const Sr800Instance *c, Sr800Status status, unsigned category, const char *fmt,
               ...)
#if defined(__MINGW32__)
    /* the win64 build uses MinGW's C99 printf family (__USE_MINGW_ANSI_STDIO), not msvcrt's */
    __attribute__((format(gnu_printf, 4, 5)))
#elif defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

const char *sr800_state_name(unsigned state);

/* SR800_STATUS_ERROR with one log line unless `c` is in one of `allowed`. */
Sr800Status sr800_check_state(Sr800Instance *c, const char *fn, unsigned allowed);

/* SR800_STATUS_ERROR with one log line unless `c` is of `interface` and in one of `allowed`. */
Sr800Status sr800_check_interface(Sr800Instance *c, const char *fn, Sr800Interface interface,
                                  unsigned allowed);

/* SR800_STATUS_ERROR with one log line when an array argument is NULL but n > 0. */
Sr800Status sr800_check_array(const Sr800Instance *c, const char *fn, const char *arg,
                              const void *p, size_t n);

/* Log why the hybrid integrator or a model evaluation failed. */
void sr800_log_failure(const Sr800Instance *c, Sr800Status status, const char *what,
                       Sr800Result res);

/* Event hook for the integrator that logs switches under logEvents. */
Sr800EventSink sr800_event_sink(Sr800Instance *c);

Sr800Status sr800_set_debug_logging(Sr800Instance *c, const char *fn, int logging_on,
                                    size_t n, const char *const categories[]);
Sr800Status sr800_setup_experiment(Sr800Instance *c, const char *fn, double start_time,
                                   int stop_time_defined, double stop_time);
Sr800Status sr800_enter_initialization(Sr800Instance *c, const char *fn);
Sr800Status sr800_exit_initialization(Sr800Instance *c, const char *fn);
Sr800Status sr800_terminate(Sr800Instance *c, const char *fn);
Sr800Status sr800_reset(Sr800Instance *c, const char *fn);

/* --- variables, directional derivatives, snapshots (sr800_values.c) --- */

Sr800Status sr800_get_reals(Sr800Instance *c, const char *fn, const unsigned vr[], size_t n,
                            double value[]);
Sr800Status sr800_set_reals(Sr800Instance *c, const char *fn, const unsigned vr[], size_t n,
                            const double value[]);
/* For the variable types the FMU does not have: any value reference is unknown. */
Sr800Status sr800_no_such_variables(Sr800Instance *c, const char *fn, int setter,
                                    const unsigned vr[], size_t n, const void *value);
Sr800Status sr800_directional_derivative(Sr800Instance *c, const char *fn,
                                         const unsigned unknown[], size_t n_unknown,
                                         const unsigned known[], size_t n_known,
                                         const double seed[], double sensitivity[]);
Sr800Status sr800_get_snapshot(Sr800Instance *c, const char *fn, void **snapshot);
Sr800Status sr800_set_snapshot(Sr800Instance *c, const char *fn, const void *snapshot);
Sr800Status sr800_free_snapshot(Sr800Instance *c, const char *fn, void **snapshot);
Sr800Status sr800_serialized_size(Sr800Instance *c, const char *fn, const void *snapshot,
                                  size_t *size);
Sr800Status sr800_serialize(Sr800Instance *c, const char *fn, const void *snapshot,
                            char bytes[], size_t size);
Sr800Status sr800_deserialize(Sr800Instance *c, const char *fn, const char bytes[],
                              size_t size, void **snapshot);

/* --- co-simulation (sr800_cosimulation.c) --- */

Sr800Status sr800_do_step(Sr800Instance *c, const char *fn, double t, double h);
Sr800Status sr800_cancel_step(Sr800Instance *c, const char *fn);
/* Refusals of input and output derivatives (canInterpolateInputs false, order 0). */
Sr800Status sr800_input_derivatives(Sr800Instance *c, const char *fn, size_t n);
Sr800Status sr800_output_derivatives(Sr800Instance *c, const char *fn, size_t n);
/* Status queries; sr800_no_such_status refuses a kind the FMU has no status of. */
Sr800Status sr800_step_status(Sr800Instance *c, const char *fn, Sr800Status *value);
Sr800Status sr800_last_successful_time(Sr800Instance *c, const char *fn, double *value);
Sr800Status sr800_terminated_status(Sr800Instance *c, const char *fn, int *value);
Sr800Status sr800_pending_status(Sr800Instance *c, const char *fn, const char **value);
Sr800Status sr800_no_such_status(Sr800Instance *c, const char *fn, const char *type, int kind);

/* --- model exchange (sr800_modelexchange.c) --- */

Sr800Status sr800_enter_event_mode(Sr800Instance *c, const char *fn);
Sr800Status sr800_new_discrete_states(Sr800Instance *c, const char *fn, Sr800EventInfo *info);
Sr800Status sr800_enter_continuous_time_mode(Sr800Instance *c, const char *fn);
Sr800Status sr800_completed_integrator_step(Sr800Instance *c, const char *fn,
                                            int *enter_event_mode, int *terminate);
Sr800Status sr800_set_time(Sr800Instance *c, const char *fn, double time);
Sr800Status sr800_set_continuous_states(Sr800Instance *c, const char *fn, const double x[],
                                        size_t n);
Sr800Status sr800_get_derivatives(Sr800Instance *c, const char *fn, double dx[], size_t n);
Sr800Status sr800_get_event_indicators(Sr800Instance *c, const char *fn, double z[], size_t n);
Sr800Status sr800_get_continuous_states(Sr800Instance *c, const char *fn, double x[],
                                        size_t n);
Sr800Status sr800_get_nominals(Sr800Instance *c, const char *fn, double nominal[], size_t n);

#endif

/* The PD controller FMU's version-neutral core (variables, instance, law, step), shared by pd_fmi2.c and pd_fmi3.c. */
#ifndef PD_CORE_H
#define PD_CORE_H

#include <stddef.h>

/* The variant, chosen at compile time (tests/support/controller_fmus.py's VARIANTS):
 * PD_DELAYED    the outputs are the law of the inputs set before the last doStep (no direct
 *               feedthrough); without it they are the law of the current inputs (feedthrough);
 * PD_NOSTATE    the FMU state functions refuse (canGetAndSetFMUstate="false");
 * PD_NOINSTANCE instantiation fails;
 * PD_CRASH      instantiation ends the host process (abort);
 * PD_DIRECTIONAL fmi2GetDirectionalDerivative, fmi3GetDirectionalDerivative give the torques'
 *               derivatives in the inputs (providesDirectionalDerivative(s)="true");
 * PD_LOGGED     declares the joint-1 errors e1 = q1d - q1 (a local) and ed1 = q1d_dot - qd1
 *               (an output), which the other variants compute but do not declare.
 * Foreign conventions (tests/support/foreign_controller_fmus.py), with any of the above:
 * PD_NEGATED    the outputs are the torques' negatives;
 * PD_DEGREES    the gains start per degree (the inputs are then in degrees).
 * Every variant has the switches below; only the variant "switches" declares them. */

/* Value references, as tests/support/controller_fmus.py's VARIABLES number them; 0 is FMI 3.0's
 * independent variable time (FMI 2.0 does not declare it). */
enum {
    PD_TIME,
    PD_Q1, PD_Q2, PD_QD1, PD_QD2, PD_Q1D, PD_Q2D, PD_Q1D_DOT, PD_Q2D_DOT,
    PD_TAU1, PD_TAU2,
    PD_KP1, PD_KP2, PD_KV1, PD_KV2, PD_FAIL_AT, PD_NAN_AT,
    PD_E1, PD_ED1,
    PD_MODE, PD_USE_KV, PD_LAW,
    PD_NVR
};

/* The switches PD_MODE, PD_USE_KV, PD_LAW (an integer, a Boolean, an enumeration) select
 * the law: the velocity term counts only with mode 0 (1: P only), use_kv true and law
 * PD_LAW_PD (PD_LAW_P: P only). */
enum { PD_LAW_PD = 1, PD_LAW_P = 2 };
/* A set of switches, as the setter of one type accepts them. */
#define PD_SWITCH(vr) (1u << ((vr) - PD_MODE))

typedef enum { PD_OK, PD_ERROR } PdStatus;
typedef enum { PD_INSTANTIATED, PD_INITIALIZATION, PD_STEPPING, PD_TERMINATED } PdMode;

/* Everything an FMU state holds: a copy of it restores the instance exactly. */
typedef struct {
    double values[PD_NVR]; /* by value reference; values[PD_TIME] is the current time */
    double held[2];        /* PD_DELAYED: the torques the last doStep computed */
    PdMode mode;
} PdState;

typedef struct PdInstance PdInstance;
/* Passes one finished message to the importer's logger (error says which status). */
typedef void (*PdEmit)(const PdInstance *instance, int error, const char *message);

/* The version-neutral part of an instance; each FMI version's instance starts with one. */
struct PdInstance {
    PdState state;
    PdEmit emit;
    char *name;
};

void pd_setup(PdInstance *instance, char *name, PdEmit emit);
void pd_log(const PdInstance *instance, int error, const char *format, ...);
PdStatus pd_set(PdInstance *instance, const char *fn, const unsigned vr[], size_t n,
                const double values[]);
PdStatus pd_get(const PdInstance *instance, const char *fn, const unsigned vr[], size_t n,
                double values[]);
PdStatus pd_check_switch(const PdInstance *instance, const char *fn, unsigned accepted,
                         unsigned vr, long long value);
void pd_put_switch(PdInstance *instance, unsigned vr, long long value);
PdStatus pd_get_switch(const PdInstance *instance, const char *fn, unsigned accepted,
                       unsigned vr, long long *value);
PdStatus pd_enter_initialization(PdInstance *instance, const char *fn, double start_time);
PdStatus pd_exit_initialization(PdInstance *instance, const char *fn);
PdStatus pd_do_step(PdInstance *instance, const char *fn, double t, double h);
PdStatus pd_terminate(PdInstance *instance, const char *fn);
void pd_reset(PdInstance *instance);
PdStatus pd_get_state(const PdInstance *instance, const char *fn, void **state);
PdStatus pd_set_state(PdInstance *instance, const char *fn, const void *state);
PdStatus pd_free_state(const PdInstance *instance, const char *fn, void **state);
PdStatus pd_directional(const PdInstance *instance, const char *fn, const unsigned unknown[],
                        size_t n_unknown, const unsigned known[], size_t n_known,
                        const double seed[], double out[]);
PdStatus pd_refuse(const PdInstance *instance, const char *fn);

#endif

/*
 * fmu_wrapper.c -- the FMI 2.0 / FMI 3.0 co-simulation interface shared by both controller FMUs.
 *
 * Which standard is built is decided by FMI_VERSION in the generated "config.h" (2 or 3); the model
 * equations are in preview_controller.c or linear_controller.c behind the interface of
 * "controller.h". The wrapper owns the state machine, the variable access by value reference, the
 * argument checks, the time bookkeeping and the logging:
 *
 *  - every refused call (wrong state, unknown value reference, non-finite or inadmissible value,
 *    wrong communication time or step size) returns Error, logs the reason, and changes nothing;
 *  - a non-finite result (overflow) returns Error and puts the instance into an error state from
 *    which only reset or free lead out; outputs are never returned silently as NaN or inf;
 *  - time is t0 + k*T with an integer sample counter k, never accumulated;
 *  - doStep(t_k, h) with h = m*T (integer m >= 1, tolerance STEP_TOL*T) commits m samples with
 *    the inputs held; outputs are computed on demand from the current inputs and state (direct
 *    feedthrough of f_n and preview to v_n).
 *
 * No libm function is used (isfinite is a macro), so the binary links without -lm.
 */
#include <float.h>
#include <math.h> /* isfinite */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "controller.h"

#if FMI_VERSION == 2
#include "fmi2Functions.h"
typedef fmi2Status Status;
#define ST_OK fmi2OK
#define ST_ERROR fmi2Error
#elif FMI_VERSION == 3
#include "fmi3Functions.h"
typedef fmi3Status Status;
#define ST_OK fmi3OK
#define ST_ERROR fmi3Error
#else
#error "FMI_VERSION must be 2 or 3"
#endif

/* ---------------------------------------------------------------------------------------------- */
/* variable table (from config.h)                                                                  */

enum { VK_NONE = 0, VK_INDEPENDENT = 1, VK_INPUT = 2, VK_OUTPUT = 3, VK_PARAMETER = 4 };

static const double START[NR] = START_VALUES;
static const unsigned char SLOT_KIND[NR] = SLOT_KINDS;
static const char *const SLOT_NAME[NR] = SLOT_NAMES;
#if FMI_VERSION == 3
/* size of the variable whose first element is at each slot, 0 if no variable starts there */
static const unsigned int VAR_SIZE[NR] = VAR_SIZES;
#endif

/* tolerance (in units of T) on communication points and step sizes */
#define STEP_TOL 1e-6
/* the largest number of samples one doStep may commit */
#define MAX_SAMPLES_PER_STEP 10000000ULL
#define INSTANCE_MAGIC 0x43544c52u /* "CTLR" */

enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR };
static const char *const MODE_NAME[] = {"Instantiated", "Initialization Mode", "Step Mode",
                                        "Terminated", "Error (reset or free the instance)"};

#define MASK(mode) (1u << (mode))
#define M_INSTANTIATED MASK(MODE_INSTANTIATED)
#define M_INIT MASK(MODE_INIT)
#define M_STEP MASK(MODE_STEP)
#define M_TERMINATED MASK(MODE_TERMINATED)
#define M_ERROR MASK(MODE_ERROR)
#define M_ANY (M_INSTANTIATED | M_INIT | M_STEP | M_TERMINATED | M_ERROR)

typedef struct {
    unsigned int magic;
    ModelData m;
    char *name;
    int logging_on;
#if FMI_VERSION == 2
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
#else
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
#endif
} Instance;

static double absd(double v) { return v < 0.0 ? -v : v; }

/* ---------------------------------------------------------------------------------------------- */
/* logging                                                                                         */

static void emit(Instance *inst, Status status, const char *category, const char *text)
{
    if (!inst || !inst->logger) return;
#if FMI_VERSION == 2
    /* the FMI 2 logger takes a printf format: escape '%' so the text is shown verbatim */
    char esc[2 * 1024 + 1];
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < sizeof esc; i++) {
        if (text[i] == '%') esc[j++] = '%';
        esc[j++] = text[i];
    }
    esc[j] = '\0';
    inst->logger(inst->env, inst->name, status, category, esc);
#else
    inst->logger(inst->env, status, category, text);
#endif
}

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static void log_text(Instance *inst, Status status, const char *category, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    emit(inst, status, category, buf);
}

/* errors are always reported; events only with debug logging on */
#define LOG_ERROR(inst, ...) log_text((inst), ST_ERROR, "logStatusError", __VA_ARGS__)
#define LOG_EVENT(inst, ...) \
    do { if ((inst)->logging_on) log_text((inst), ST_OK, "logEvents", __VA_ARGS__); } while (0)

static int valid(const Instance *inst) { return inst != NULL && inst->magic == INSTANCE_MAGIC; }

static int allowed(Instance *inst, unsigned int modes, const char *function)
{
    if (MASK(inst->m.mode) & modes) return 1;
    LOG_ERROR(inst, "%s: not allowed in state %s", function, MODE_NAME[inst->m.mode]);
    return 0;
}

#define CHECK(inst, modes, fn)                                \
    do {                                                      \
        if (!valid(inst)) return ST_ERROR;                    \
        if (!allowed((inst), (modes), (fn))) return ST_ERROR; \
    } while (0)

static Status unsupported(Instance *inst, const char *function)
{
    if (!valid(inst)) return ST_ERROR;
    LOG_ERROR(inst, "%s: not supported by %s", function, MODEL_IDENTIFIER_STRING);
    return ST_ERROR;
}

/* ---------------------------------------------------------------------------------------------- */
/* instance life cycle                                                                             */

static void current_time_update(ModelData *m)
{
    m->r[OFF_TIME] = m->t0 + (double)m->k * m->r[OFF_T];
}

static void set_defaults(Instance *inst)
{
    ModelData *m = &inst->m;
    memcpy(m->r, START, sizeof START);
    m->t0 = 0.0;
    m->k = 0;
    m->outputs_valid = 0;
    m->aux_valid = 0;
    ctrl_reset_state(m);
    current_time_update(m);
    m->mode = MODE_INSTANTIATED;
}

static Instance *new_instance(const char *name, int logging_on)
{
    Instance *inst = (Instance *)calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    const char *nm = name ? name : "";
    inst->name = (char *)malloc(strlen(nm) + 1);
    if (!inst->name) {
        free(inst);
        return NULL;
    }
    strcpy(inst->name, nm);
    inst->magic = INSTANCE_MAGIC;
    inst->logging_on = logging_on;
    set_defaults(inst);
    return inst;
}

static void free_instance(Instance *inst)
{
    if (!valid(inst)) return;
    inst->magic = 0;
    free(inst->name);
    free(inst);
}

static int check_token(const char *token)
{
    return token != NULL && strcmp(token, INSTANTIATION_TOKEN) == 0;
}

static Status enter_init(Instance *inst, double start_time, const char *fn)
{
    if (!isfinite(start_time)) {
        LOG_ERROR(inst, "%s: start time must be finite, got %g", fn, start_time);
        return ST_ERROR;
    }
    inst->m.t0 = start_time;
    inst->m.k = 0;
    current_time_update(&inst->m);
    inst->m.mode = MODE_INIT;
    LOG_EVENT(inst, "%s: start time %.17g s, sample period T = %.17g s", fn, start_time,
              inst->m.r[OFF_T]);
    return ST_OK;
}

static Status reset_instance(Instance *inst)
{
    set_defaults(inst);
    LOG_EVENT(inst, "reset: all variables back to their start values, controller state zero");
    return ST_OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* variable access                                                                                 */

static const char *kind_name(unsigned char kind)
{
    switch (kind) {
    case VK_INDEPENDENT: return "the independent variable";
    case VK_INPUT: return "an input";
    case VK_OUTPUT: return "an output";
    case VK_PARAMETER: return "a parameter";
    default: return "not a variable";
    }
}

/* may a variable of `kind` be set in the current mode? NULL if yes, else why not */
static const char *set_refusal(const Instance *inst, unsigned char kind)
{
    const int mode = inst->m.mode;
    switch (kind) {
    case VK_INPUT:
        if (mode == MODE_INSTANTIATED || mode == MODE_INIT || mode == MODE_STEP) return NULL;
        return "inputs can be set only when instantiated, in initialization mode or in step mode";
    case VK_PARAMETER:
        if (mode == MODE_INSTANTIATED || mode == MODE_INIT) return NULL;
        return "parameters are fixed: set them before exitInitializationMode (or reset first)";
    default:
        return "only inputs and parameters can be set";
    }
}

/* NULL if `v` is admissible for slot `off`, else why not */
static const char *value_refusal(size_t off, double v)
{
    if (!isfinite(v)) return "the value must be finite (NaN and inf are refused)";
    if (off == OFF_T && !(v > 0.0)) return "the sample period T must be > 0 s";
    if (off == OFF_KT && !(v > 0.0)) return "the stiffness Kt must be > 0 N/m";
    return ctrl_check_value(off, v);
}

/* validate one element about to be written; 0 if fine */
static int check_slot_set(Instance *inst, const char *fn, size_t off, double v)
{
    /* fast path of every sample: a finite input while instantiated, initialising or stepping */
    if (SLOT_KIND[off] == VK_INPUT && inst->m.mode <= MODE_STEP && isfinite(v)) return 0;
    const char *why = set_refusal(inst, SLOT_KIND[off]);
    if (why) {
        LOG_ERROR(inst, "%s: %s is %s: %s (state %s)", fn, SLOT_NAME[off],
                  kind_name(SLOT_KIND[off]), why, MODE_NAME[inst->m.mode]);
        return -1;
    }
    why = value_refusal(off, v);
    if (why) {
        LOG_ERROR(inst, "%s: %s = %.17g refused: %s", fn, SLOT_NAME[off], v, why);
        return -1;
    }
    return 0;
}

static void note_set(ModelData *m, size_t off)
{
    m->outputs_valid = 0;
    if (SLOT_KIND[off] == VK_PARAMETER) { /* derived values and the clock depend on them */
        m->aux_valid = 0;
        if (off == OFF_T) current_time_update(m);
    }
}

static Status ensure_outputs(Instance *inst, const char *fn)
{
    ModelData *m = &inst->m;
    if (m->outputs_valid) return ST_OK;
    if (ctrl_outputs(m) != 0) {
        m->mode = MODE_ERROR;
        LOG_ERROR(inst,
                  "%s: the outputs of sample %llu are not finite (overflow of the controller "
                  "state, or extreme parameters); the instance must be reset",
                  fn, m->k);
        return ST_ERROR;
    }
    m->outputs_valid = 1;
    return ST_OK;
}

/* more value references than this in one call are refused as absurd (a corrupted count) */
#define MAX_REFS_PER_CALL (1u << 20)

static int null_args(Instance *inst, const char *fn, size_t nvr, const void *vr, const void *values)
{
    if (nvr > MAX_REFS_PER_CALL) {
        LOG_ERROR(inst, "%s: %zu value references in one call is absurd (at most %u)", fn, nvr,
                  MAX_REFS_PER_CALL);
        return 1;
    }
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        LOG_ERROR(inst, "%s: NULL value reference or value array with nvr = %zu", fn, nvr);
        return 1;
    }
    return 0;
}

#if FMI_VERSION == 2
static Status get_reals(Instance *inst, const fmi2ValueReference vr[], size_t nvr, double value[])
{
    const char *fn = "fmi2GetReal";
    CHECK(inst, M_INIT | M_STEP | M_TERMINATED, fn);
    if (null_args(inst, fn, nvr, vr, value)) return ST_ERROR;
    int need_outputs = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NR || SLOT_KIND[vr[i]] == VK_NONE) {
            LOG_ERROR(inst, "%s: unknown value reference %u", fn, vr[i]);
            return ST_ERROR;
        }
        need_outputs |= SLOT_KIND[vr[i]] == VK_OUTPUT;
    }
    if (need_outputs && ensure_outputs(inst, fn) != ST_OK) return ST_ERROR;
    for (size_t i = 0; i < nvr; i++) value[i] = inst->m.r[vr[i]];
    return ST_OK;
}

static Status set_reals(Instance *inst, const fmi2ValueReference vr[], size_t nvr,
                        const double value[])
{
    const char *fn = "fmi2SetReal";
    CHECK(inst, M_INSTANTIATED | M_INIT | M_STEP, fn);
    if (null_args(inst, fn, nvr, vr, value)) return ST_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NR || SLOT_KIND[vr[i]] == VK_NONE) {
            LOG_ERROR(inst, "%s: unknown value reference %u", fn, vr[i]);
            return ST_ERROR;
        }
        if (check_slot_set(inst, fn, vr[i], value[i]) != 0) return ST_ERROR;
    }
    for (size_t i = 0; i < nvr; i++) {
        inst->m.r[vr[i]] = value[i];
        note_set(&inst->m, vr[i]);
    }
    return ST_OK;
}
#else
/* number of values behind the value references, or 0 (after logging) if one is unknown */
static size_t count_values(Instance *inst, const char *fn, const fmi3ValueReference vr[], size_t nvr)
{
    size_t total = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NR || VAR_SIZE[vr[i]] == 0) {
            LOG_ERROR(inst, "%s: unknown value reference %u", fn, vr[i]);
            return 0;
        }
        total += VAR_SIZE[vr[i]];
    }
    return total;
}

static int check_count(Instance *inst, const char *fn, const fmi3ValueReference vr[], size_t nvr,
                       size_t nValues)
{
    if (nvr == 0) return nValues == 0 ? 0 : (LOG_ERROR(inst, "%s: nValues = %zu without value "
                                                       "references", fn, nValues), -1);
    const size_t total = count_values(inst, fn, vr, nvr);
    if (total == 0) return -1;
    if (total != nValues) {
        LOG_ERROR(inst, "%s: the %zu value references have %zu values, but nValues = %zu", fn,
                  nvr, total, nValues);
        return -1;
    }
    return 0;
}

static Status get_reals(Instance *inst, const fmi3ValueReference vr[], size_t nvr, double value[],
                        size_t nValues)
{
    const char *fn = "fmi3GetFloat64";
    CHECK(inst, M_INIT | M_STEP | M_TERMINATED, fn);
    if (null_args(inst, fn, nvr, vr, value)) return ST_ERROR;
    if (check_count(inst, fn, vr, nvr, nValues) != 0) return ST_ERROR;
    int need_outputs = 0;
    for (size_t i = 0; i < nvr; i++) need_outputs |= SLOT_KIND[vr[i]] == VK_OUTPUT;
    if (need_outputs && ensure_outputs(inst, fn) != ST_OK) return ST_ERROR;
    size_t j = 0;
    for (size_t i = 0; i < nvr; i++) {
        memcpy(value + j, inst->m.r + vr[i], VAR_SIZE[vr[i]] * sizeof(double));
        j += VAR_SIZE[vr[i]];
    }
    return ST_OK;
}

static Status set_reals(Instance *inst, const fmi3ValueReference vr[], size_t nvr,
                        const double value[], size_t nValues)
{
    const char *fn = "fmi3SetFloat64";
    CHECK(inst, M_INSTANTIATED | M_INIT | M_STEP, fn);
    if (null_args(inst, fn, nvr, vr, value)) return ST_ERROR;
    if (check_count(inst, fn, vr, nvr, nValues) != 0) return ST_ERROR;
    size_t j = 0;
    for (size_t i = 0; i < nvr; i++)
        for (size_t e = 0; e < VAR_SIZE[vr[i]]; e++, j++)
            if (check_slot_set(inst, fn, vr[i] + e, value[j]) != 0) return ST_ERROR;
    j = 0;
    for (size_t i = 0; i < nvr; i++) {
        for (size_t e = 0; e < VAR_SIZE[vr[i]]; e++) {
            inst->m.r[vr[i] + e] = value[j++];
            note_set(&inst->m, vr[i] + e);
        }
    }
    return ST_OK;
}
#endif

/* ---------------------------------------------------------------------------------------------- */
/* stepping                                                                                        */

static Status do_step(Instance *inst, double t, double h, const char *fn)
{
    CHECK(inst, M_STEP, fn);
    ModelData *m = &inst->m;
    const double T = m->r[OFF_T];
    const double expected = m->t0 + (double)m->k * T;
    if (!isfinite(t) || !isfinite(h)) {
        LOG_ERROR(inst, "%s: communication point %g and step size %g must be finite", fn, t, h);
        return ST_ERROR;
    }
    if (absd(t - expected) > STEP_TOL * T + 4.0 * DBL_EPSILON * absd(expected)) {
        LOG_ERROR(inst,
                  "%s: communication point %.17g s refused: the FMU is at t = %.17g s "
                  "(sample %llu, T = %.17g s)",
                  fn, t, expected, m->k, T);
        return ST_ERROR;
    }
    const double ratio = h / T;
    if (!(ratio >= 0.5) || ratio > (double)MAX_SAMPLES_PER_STEP + 0.5) {
        LOG_ERROR(inst,
                  "%s: step size %.17g s refused: it must be m*T with an integer 1 <= m <= %llu "
                  "(T = %.17g s)",
                  fn, h, (unsigned long long)MAX_SAMPLES_PER_STEP, T);
        return ST_ERROR;
    }
    const unsigned long long samples = (unsigned long long)(ratio + 0.5);
    if (absd(h - (double)samples * T) > STEP_TOL * T) {
        LOG_ERROR(inst,
                  "%s: step size %.17g s refused: it is not an integer multiple of the sample "
                  "period T = %.17g s",
                  fn, h, T);
        return ST_ERROR;
    }
    for (unsigned long long j = 0; j < samples; j++) {
        if (ensure_outputs(inst, fn) != ST_OK) return ST_ERROR;
        if (ctrl_commit(m) != 0) {
            m->mode = MODE_ERROR;
            LOG_ERROR(inst,
                      "%s: the controller state after sample %llu is not finite (overflow); the "
                      "instance must be reset",
                      fn, m->k);
            return ST_ERROR;
        }
        m->outputs_valid = 0;
        m->k++;
    }
    current_time_update(m);
    return ST_OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* FMU state: a verbatim copy of ModelData                                                          */

#define STATE_MAGIC "CTLSTAT1"

/* magic and token lead the struct, so a state of another FMU (of another size) is recognised
 * before any of its ModelData is read */
typedef struct {
    char magic[8];
    char token[sizeof(INSTANTIATION_TOKEN)];
    ModelData m;
} SavedState;

static int own_state(const SavedState *s)
{
    return s != NULL && memcmp(s->magic, STATE_MAGIC, 8) == 0 &&
           memcmp(s->token, INSTANTIATION_TOKEN, sizeof(INSTANTIATION_TOKEN)) == 0;
}

static size_t token_length(void) { return sizeof(INSTANTIATION_TOKEN) - 1; }
static size_t serialized_size(void) { return 8 + token_length() + sizeof(ModelData); }

static Status get_state(Instance *inst, void **state, const char *fn)
{
    CHECK(inst, M_INSTANTIATED | M_INIT | M_STEP | M_TERMINATED, fn);
    if (!state) {
        LOG_ERROR(inst, "%s: NULL state pointer", fn);
        return ST_ERROR;
    }
    SavedState *s = (SavedState *)*state;
    if (!s) {
        s = (SavedState *)calloc(1, sizeof(SavedState));
        if (!s) {
            LOG_ERROR(inst, "%s: out of memory", fn);
            return ST_ERROR;
        }
    } else if (!own_state(s)) {
        LOG_ERROR(inst, "%s: the state to overwrite was not created by this FMU", fn);
        return ST_ERROR;
    }
    memcpy(s->magic, STATE_MAGIC, 8);
    memcpy(s->token, INSTANTIATION_TOKEN, sizeof(INSTANTIATION_TOKEN));
    s->m = inst->m;
    *state = s;
    return ST_OK;
}

static int model_data_sane(const ModelData *m)
{
    if (m->mode < MODE_INSTANTIATED || m->mode > MODE_TERMINATED || !isfinite(m->t0)) return 0;
    for (size_t i = 0; i < NR; i++) {
        if (!isfinite(m->r[i])) return 0;
        if (SLOT_KIND[i] == VK_PARAMETER && value_refusal(i, m->r[i]) != NULL) return 0;
    }
    for (size_t i = 0; i < NSTATE_ALLOC; i++)
        if (!isfinite(m->x[i])) return 0;
    return 1;
}

static Status set_state(Instance *inst, const void *state, const char *fn)
{
    CHECK(inst, M_ANY, fn);
    const SavedState *s = (const SavedState *)state;
    if (!own_state(s)) {
        LOG_ERROR(inst, "%s: the state was not created by this FMU", fn);
        return ST_ERROR;
    }
    inst->m = s->m;
    inst->m.aux_valid = 0;
    inst->m.outputs_valid = 0;
    return ST_OK;
}

static Status free_state(Instance *inst, void **state)
{
    if (!valid(inst)) return ST_ERROR;
    if (state && *state) {
        free(*state);
        *state = NULL;
    }
    return ST_OK;
}

static Status state_size(Instance *inst, size_t *size, const char *fn)
{
    CHECK(inst, M_ANY, fn);
    if (!size) {
        LOG_ERROR(inst, "%s: NULL size pointer", fn);
        return ST_ERROR;
    }
    *size = serialized_size();
    return ST_OK;
}

static Status serialize_state(Instance *inst, const void *state, unsigned char *out, size_t size,
                              const char *fn)
{
    CHECK(inst, M_ANY, fn);
    const SavedState *s = (const SavedState *)state;
    if (!own_state(s) || !out) {
        LOG_ERROR(inst, "%s: invalid state or buffer", fn);
        return ST_ERROR;
    }
    if (size != serialized_size()) {
        LOG_ERROR(inst, "%s: buffer size %zu, need %zu", fn, size, serialized_size());
        return ST_ERROR;
    }
    memcpy(out, STATE_MAGIC, 8);
    memcpy(out + 8, INSTANTIATION_TOKEN, token_length());
    memcpy(out + 8 + token_length(), &s->m, sizeof(ModelData));
    return ST_OK;
}

static Status deserialize_state(Instance *inst, const unsigned char *in, size_t size, void **state,
                                const char *fn)
{
    CHECK(inst, M_ANY, fn);
    if (!in || !state || size != serialized_size() || memcmp(in, STATE_MAGIC, 8) != 0 ||
        memcmp(in + 8, INSTANTIATION_TOKEN, token_length()) != 0) {
        LOG_ERROR(inst, "%s: the serialized state (%zu bytes) is not one of this FMU", fn, size);
        return ST_ERROR;
    }
    SavedState tmp;
    memcpy(tmp.magic, STATE_MAGIC, 8);
    memcpy(tmp.token, INSTANTIATION_TOKEN, sizeof(INSTANTIATION_TOKEN));
    memcpy(&tmp.m, in + 8 + token_length(), sizeof(ModelData));
    if (!model_data_sane(&tmp.m)) {
        LOG_ERROR(inst, "%s: the serialized state holds invalid values", fn);
        return ST_ERROR;
    }
    if (*state && !own_state((const SavedState *)*state)) {
        LOG_ERROR(inst, "%s: the state to overwrite was not created by this FMU", fn);
        return ST_ERROR;
    }
    SavedState *s = (SavedState *)(*state ? *state : calloc(1, sizeof(SavedState)));
    if (!s) {
        LOG_ERROR(inst, "%s: out of memory", fn);
        return ST_ERROR;
    }
    *s = tmp;
    *state = s;
    return ST_OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* debug logging                                                                                   */

static Status set_debug_logging(Instance *inst, int on, size_t n, const char *const cats[],
                                const char *fn)
{
    CHECK(inst, M_ANY, fn);
    if (n > 0 && !cats) {
        LOG_ERROR(inst, "%s: NULL categories with nCategories = %zu", fn, n);
        return ST_ERROR;
    }
    for (size_t i = 0; i < n; i++) {
        if (!cats[i] ||
            (strcmp(cats[i], "logEvents") != 0 && strcmp(cats[i], "logStatusError") != 0)) {
            LOG_ERROR(inst, "%s: unknown log category '%s'", fn, cats[i] ? cats[i] : "(null)");
            return ST_ERROR;
        }
    }
    inst->logging_on = on;
    return ST_OK;
}

#define UNUSED(x) (void)(x)

#if FMI_VERSION == 2
/* ============================================================================================== */
/* FMI 2.0                                                                                         */

#define INST ((Instance *)c)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    return set_debug_logging(INST, loggingOn, nCategories, categories, "fmi2SetDebugLogging");
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    UNUSED(fmuResourceLocation);
    UNUSED(visible);
    Instance probe; /* for logging before the instance exists */
    memset(&probe, 0, sizeof probe);
    probe.magic = INSTANCE_MAGIC;
    probe.name = (char *)(instanceName ? instanceName : "");
    if (functions) {
        probe.logger = functions->logger;
        probe.env = functions->componentEnvironment;
    }
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(&probe, "fmi2Instantiate: %s supports co-simulation only",
                  MODEL_IDENTIFIER_STRING);
        return NULL;
    }
    if (!check_token(fmuGUID)) {
        LOG_ERROR(&probe, "fmi2Instantiate: GUID '%s' does not match this FMU's '%s'",
                  fmuGUID ? fmuGUID : "(null)", INSTANTIATION_TOKEN);
        return NULL;
    }
    Instance *inst = new_instance(instanceName, loggingOn);
    if (!inst) {
        LOG_ERROR(&probe, "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->logger = probe.logger;
    inst->env = probe.env;
    LOG_EVENT(inst, "fmi2Instantiate: %s, design %s", MODEL_IDENTIFIER_STRING, DESIGN_DIGEST);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { free_instance(INST); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    UNUSED(toleranceDefined);
    UNUSED(tolerance);
    UNUSED(stopTimeDefined);
    UNUSED(stopTime);
    CHECK(INST, M_INSTANTIATED, "fmi2SetupExperiment");
    if (!isfinite(startTime)) {
        LOG_ERROR(INST, "fmi2SetupExperiment: start time must be finite, got %g", startTime);
        return fmi2Error;
    }
    INST->m.t0 = startTime;
    current_time_update(&INST->m);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CHECK(INST, M_INSTANTIATED, "fmi2EnterInitializationMode");
    return enter_init(INST, INST->m.t0, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CHECK(INST, M_INIT, "fmi2ExitInitializationMode");
    INST->m.mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    CHECK(INST, M_INIT | M_STEP, "fmi2Terminate");
    INST->m.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    CHECK(INST, M_ANY, "fmi2Reset");
    return reset_instance(INST);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    if (!valid(INST)) return fmi2Error;
    return get_reals(INST, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    if (!valid(INST)) return fmi2Error;
    return set_reals(INST, vr, nvr, value);
}

static fmi2Status no_variables(fmi2Component c, size_t nvr, const char *fn)
{
    if (!valid(INST)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    LOG_ERROR(INST, "%s: %s has no variables of this type", fn, MODEL_IDENTIFIER_STRING);
    return fmi2Error;
}

#define NO_VARIABLES2(NAME, T, CONST)                                                          \
    fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,                \
                    CONST T value[])                                                           \
    {                                                                                          \
        UNUSED(vr);                                                                            \
        UNUSED(value);                                                                         \
        return no_variables(c, nvr, #NAME);                                                    \
    }

#define NOTHING
NO_VARIABLES2(fmi2GetInteger, fmi2Integer, NOTHING)
NO_VARIABLES2(fmi2GetBoolean, fmi2Boolean, NOTHING)
NO_VARIABLES2(fmi2GetString, fmi2String, NOTHING)
NO_VARIABLES2(fmi2SetInteger, fmi2Integer, const)
NO_VARIABLES2(fmi2SetBoolean, fmi2Boolean, const)
NO_VARIABLES2(fmi2SetString, fmi2String, const)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return get_state(INST, FMUstate, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    return set_state(INST, FMUstate, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return free_state(INST, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    UNUSED(FMUstate);
    return state_size(INST, size, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    return serialize_state(INST, FMUstate, (unsigned char *)serializedState, size,
                           "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    return deserialize_state(INST, (const unsigned char *)serializedState, size, FMUstate,
                             "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    UNUSED(vUnknown_ref);
    UNUSED(nUnknown);
    UNUSED(vKnown_ref);
    UNUSED(nKnown);
    UNUSED(dvKnown);
    UNUSED(dvUnknown);
    return unsupported(INST, "fmi2GetDirectionalDerivative");
}

/* model exchange: exported so that every FMI 2 symbol exists, but not provided */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return unsupported(INST, "fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo)
{
    UNUSED(fmi2eventInfo);
    return unsupported(INST, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return unsupported(INST, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    UNUSED(noSetFMUStatePriorToCurrentPoint);
    UNUSED(enterEventMode);
    UNUSED(terminateSimulation);
    return unsupported(INST, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    UNUSED(time);
    return unsupported(INST, "fmi2SetTime");
}

#define NO_ME_ARRAY2(NAME, CONST)                                                              \
    fmi2Status NAME(fmi2Component c, CONST fmi2Real x[], size_t nx)                            \
    {                                                                                          \
        UNUSED(x);                                                                             \
        UNUSED(nx);                                                                            \
        return unsupported(INST, #NAME);                                                       \
    }

NO_ME_ARRAY2(fmi2SetContinuousStates, const)
NO_ME_ARRAY2(fmi2GetDerivatives, NOTHING)
NO_ME_ARRAY2(fmi2GetEventIndicators, NOTHING)
NO_ME_ARRAY2(fmi2GetContinuousStates, NOTHING)
NO_ME_ARRAY2(fmi2GetNominalsOfContinuousStates, NOTHING)

/* co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    UNUSED(vr);
    UNUSED(nvr);
    UNUSED(order);
    UNUSED(value);
    return unsupported(INST, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    UNUSED(vr);
    UNUSED(nvr);
    UNUSED(order);
    UNUSED(value);
    return unsupported(INST, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    UNUSED(noSetFMUStatePriorToCurrentPoint);
    if (!valid(INST)) return fmi2Error;
    return do_step(INST, currentCommunicationPoint, communicationStepSize, "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(INST, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    UNUSED(s);
    UNUSED(value);
    return unsupported(INST, "fmi2GetStatus (doStep never returns fmi2Pending)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    CHECK(INST, M_ANY, "fmi2GetRealStatus");
    if (s == fmi2LastSuccessfulTime && value) {
        *value = INST->m.r[OFF_TIME];
        return fmi2OK;
    }
    return unsupported(INST, "fmi2GetRealStatus (only fmi2LastSuccessfulTime)");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    UNUSED(s);
    UNUSED(value);
    return unsupported(INST, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    CHECK(INST, M_ANY, "fmi2GetBooleanStatus");
    if (s == fmi2Terminated && value) {
        *value = fmi2False;
        return fmi2OK;
    }
    return unsupported(INST, "fmi2GetBooleanStatus (only fmi2Terminated)");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    UNUSED(s);
    UNUSED(value);
    return unsupported(INST, "fmi2GetStringStatus");
}

#else
/* ============================================================================================== */
/* FMI 3.0                                                                                         */

#define INST ((Instance *)instance)

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    return set_debug_logging(INST, loggingOn, nCategories, categories, "fmi3SetDebugLogging");
}

static void log_refusal(fmi3InstanceEnvironment env, fmi3LogMessageCallback log, const char *text)
{
    if (log) log(env, fmi3Error, "logStatusError", text);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    UNUSED(instanceName);
    UNUSED(instantiationToken);
    UNUSED(resourcePath);
    UNUSED(visible);
    UNUSED(loggingOn);
    log_refusal(instanceEnvironment, logMessage,
                "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    UNUSED(resourcePath);
    UNUSED(visible);
    UNUSED(earlyReturnAllowed);
    UNUSED(requiredIntermediateVariables);
    UNUSED(intermediateUpdate);
    Instance probe; /* for logging before the instance exists */
    memset(&probe, 0, sizeof probe);
    probe.magic = INSTANCE_MAGIC;
    probe.logger = logMessage;
    probe.env = instanceEnvironment;
    if (!check_token(instantiationToken)) {
        LOG_ERROR(&probe,
                  "fmi3InstantiateCoSimulation: instantiation token '%s' does not match this "
                  "FMU's '%s'",
                  instantiationToken ? instantiationToken : "(null)", INSTANTIATION_TOKEN);
        return NULL;
    }
    if (eventModeUsed) {
        LOG_ERROR(&probe, "fmi3InstantiateCoSimulation: event mode is not supported");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        LOG_ERROR(&probe,
                  "fmi3InstantiateCoSimulation: intermediate variable access is not supported");
        return NULL;
    }
    Instance *inst = new_instance(instanceName, loggingOn);
    if (!inst) {
        LOG_ERROR(&probe, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    inst->logger = logMessage;
    inst->env = instanceEnvironment;
    LOG_EVENT(inst, "fmi3InstantiateCoSimulation: %s, design %s", MODEL_IDENTIFIER_STRING,
              DESIGN_DIGEST);
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    UNUSED(instanceName);
    UNUSED(instantiationToken);
    UNUSED(resourcePath);
    UNUSED(visible);
    UNUSED(loggingOn);
    UNUSED(clockUpdate);
    UNUSED(lockPreemption);
    UNUSED(unlockPreemption);
    log_refusal(instanceEnvironment, logMessage,
                "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free_instance(INST); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    UNUSED(toleranceDefined);
    UNUSED(tolerance);
    UNUSED(stopTimeDefined);
    UNUSED(stopTime);
    CHECK(INST, M_INSTANTIATED, "fmi3EnterInitializationMode");
    return enter_init(INST, startTime, "fmi3EnterInitializationMode");
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    CHECK(INST, M_INIT, "fmi3ExitInitializationMode");
    INST->m.mode = MODE_STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    return unsupported(INST, "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    CHECK(INST, M_INIT | M_STEP, "fmi3Terminate");
    INST->m.mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    CHECK(INST, M_ANY, "fmi3Reset");
    return reset_instance(INST);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    if (!valid(INST)) return fmi3Error;
    return get_reals(INST, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    if (!valid(INST)) return fmi3Error;
    return set_reals(INST, valueReferences, nValueReferences, values, nValues);
}

static fmi3Status no_variables(fmi3Instance instance, size_t nvr, const char *fn)
{
    if (!valid(INST)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    LOG_ERROR(INST, "%s: %s has no variables of this type", fn, MODEL_IDENTIFIER_STRING);
    return fmi3Error;
}

#define NO_VARIABLES3(NAME, T, CONST)                                                          \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],        \
                    size_t nValueReferences, CONST T values[], size_t nValues)                 \
    {                                                                                          \
        UNUSED(valueReferences);                                                               \
        UNUSED(values);                                                                        \
        UNUSED(nValues);                                                                       \
        return no_variables(instance, nValueReferences, #NAME);                                \
    }

#define NOTHING
NO_VARIABLES3(fmi3GetFloat32, fmi3Float32, NOTHING)
NO_VARIABLES3(fmi3GetInt8, fmi3Int8, NOTHING)
NO_VARIABLES3(fmi3GetUInt8, fmi3UInt8, NOTHING)
NO_VARIABLES3(fmi3GetInt16, fmi3Int16, NOTHING)
NO_VARIABLES3(fmi3GetUInt16, fmi3UInt16, NOTHING)
NO_VARIABLES3(fmi3GetInt32, fmi3Int32, NOTHING)
NO_VARIABLES3(fmi3GetUInt32, fmi3UInt32, NOTHING)
NO_VARIABLES3(fmi3GetInt64, fmi3Int64, NOTHING)
NO_VARIABLES3(fmi3GetUInt64, fmi3UInt64, NOTHING)
NO_VARIABLES3(fmi3GetBoolean, fmi3Boolean, NOTHING)
NO_VARIABLES3(fmi3GetString, fmi3String, NOTHING)
NO_VARIABLES3(fmi3SetFloat32, fmi3Float32, const)
NO_VARIABLES3(fmi3SetInt8, fmi3Int8, const)
NO_VARIABLES3(fmi3SetUInt8, fmi3UInt8, const)
NO_VARIABLES3(fmi3SetInt16, fmi3Int16, const)
NO_VARIABLES3(fmi3SetUInt16, fmi3UInt16, const)
NO_VARIABLES3(fmi3SetInt32, fmi3Int32, const)
NO_VARIABLES3(fmi3SetUInt32, fmi3UInt32, const)
NO_VARIABLES3(fmi3SetInt64, fmi3Int64, const)
NO_VARIABLES3(fmi3SetUInt64, fmi3UInt64, const)
NO_VARIABLES3(fmi3SetBoolean, fmi3Boolean, const)
NO_VARIABLES3(fmi3SetString, fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    UNUSED(valueReferences);
    UNUSED(valueSizes);
    UNUSED(values);
    UNUSED(nValues);
    return no_variables(instance, nValueReferences, "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    UNUSED(valueReferences);
    UNUSED(valueSizes);
    UNUSED(values);
    UNUSED(nValues);
    return no_variables(instance, nValueReferences, "fmi3SetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    UNUSED(valueReferences);
    UNUSED(values);
    return no_variables(instance, nValueReferences, "fmi3GetClock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    UNUSED(valueReferences);
    UNUSED(values);
    return no_variables(instance, nValueReferences, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    UNUSED(valueReference);
    UNUSED(nDependencies);
    return unsupported(INST, "fmi3GetNumberOfVariableDependencies (see <ModelStructure>)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    UNUSED(dependent);
    UNUSED(elementIndicesOfDependent);
    UNUSED(independents);
    UNUSED(elementIndicesOfIndependents);
    UNUSED(dependencyKinds);
    UNUSED(nDependencies);
    return unsupported(INST, "fmi3GetVariableDependencies (see <ModelStructure>)");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return get_state(INST, FMUState, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    return set_state(INST, FMUState, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return free_state(INST, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    UNUSED(FMUState);
    return state_size(INST, size, "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    return serialize_state(INST, FMUState, (unsigned char *)serializedState, size,
                           "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    return deserialize_state(INST, (const unsigned char *)serializedState, size, FMUState,
                             "fmi3DeserializeFMUState");
}

#define NO_DERIVATIVE3(NAME)                                                                   \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference unknowns[],               \
                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,       \
                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],         \
                    size_t nSensitivity)                                                       \
    {                                                                                          \
        UNUSED(unknowns);                                                                      \
        UNUSED(nUnknowns);                                                                     \
        UNUSED(knowns);                                                                        \
        UNUSED(nKnowns);                                                                       \
        UNUSED(seed);                                                                          \
        UNUSED(nSeed);                                                                         \
        UNUSED(sensitivity);                                                                   \
        UNUSED(nSensitivity);                                                                  \
        return unsupported(INST, #NAME);                                                       \
    }

NO_DERIVATIVE3(fmi3GetDirectionalDerivative)
NO_DERIVATIVE3(fmi3GetAdjointDerivative)

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return unsupported(INST, "fmi3EnterConfigurationMode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return unsupported(INST, "fmi3ExitConfigurationMode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(intervals);
    UNUSED(qualifiers);
    return unsupported(INST, "fmi3GetIntervalDecimal (no clocks)");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(counters);
    UNUSED(resolutions);
    UNUSED(qualifiers);
    return unsupported(INST, "fmi3GetIntervalFraction (no clocks)");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(shifts);
    return unsupported(INST, "fmi3GetShiftDecimal (no clocks)");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(counters);
    UNUSED(resolutions);
    return unsupported(INST, "fmi3GetShiftFraction (no clocks)");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(intervals);
    return unsupported(INST, "fmi3SetIntervalDecimal (no clocks)");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(counters);
    UNUSED(resolutions);
    return unsupported(INST, "fmi3SetIntervalFraction (no clocks)");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(shifts);
    return unsupported(INST, "fmi3SetShiftDecimal (no clocks)");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(counters);
    UNUSED(resolutions);
    return unsupported(INST, "fmi3SetShiftFraction (no clocks)");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return unsupported(INST, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    UNUSED(discreteStatesNeedUpdate);
    UNUSED(terminateSimulation);
    UNUSED(nominalsOfContinuousStatesChanged);
    UNUSED(valuesOfContinuousStatesChanged);
    UNUSED(nextEventTimeDefined);
    UNUSED(nextEventTime);
    return unsupported(INST, "fmi3UpdateDiscreteStates (no event mode)");
}

/* model exchange: exported so that every FMI 3 symbol exists, but not provided */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return unsupported(INST, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    UNUSED(noSetFMUStatePriorToCurrentPoint);
    UNUSED(enterEventMode);
    UNUSED(terminateSimulation);
    return unsupported(INST, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    UNUSED(time);
    return unsupported(INST, "fmi3SetTime");
}

#define NO_ME_ARRAY3(NAME, CONST)                                                              \
    fmi3Status NAME(fmi3Instance instance, CONST fmi3Float64 x[], size_t nx)                   \
    {                                                                                          \
        UNUSED(x);                                                                             \
        UNUSED(nx);                                                                            \
        return unsupported(INST, #NAME);                                                       \
    }

NO_ME_ARRAY3(fmi3SetContinuousStates, const)
NO_ME_ARRAY3(fmi3GetContinuousStateDerivatives, NOTHING)
NO_ME_ARRAY3(fmi3GetEventIndicators, NOTHING)
NO_ME_ARRAY3(fmi3GetContinuousStates, NOTHING)
NO_ME_ARRAY3(fmi3GetNominalsOfContinuousStates, NOTHING)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    CHECK(INST, M_ANY, "fmi3GetNumberOfEventIndicators");
    if (!nEventIndicators) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    CHECK(INST, M_ANY, "fmi3GetNumberOfContinuousStates");
    if (!nContinuousStates) return fmi3Error;
    *nContinuousStates = 0;
    return fmi3OK;
}

/* co-simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return unsupported(INST,
                       "fmi3EnterStepMode (no event mode: exitInitializationMode enters step mode)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    UNUSED(valueReferences);
    UNUSED(nValueReferences);
    UNUSED(orders);
    UNUSED(values);
    UNUSED(nValues);
    return unsupported(INST, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    UNUSED(noSetFMUStatePriorToCurrentPoint);
    if (!valid(INST)) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    const fmi3Status status =
        do_step(INST, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
    if (lastSuccessfulTime) *lastSuccessfulTime = INST->m.r[OFF_TIME];
    return status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    UNUSED(clockReference);
    UNUSED(activationTime);
    return unsupported(INST, "fmi3ActivateModelPartition");
}

#endif

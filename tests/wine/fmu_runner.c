/* The win64 binary of an FMU as a Windows master sees it (issue 21): cross-compiled with
 * mingw-w64 and run under Wine by tests/tests/platform_win64.rs.
 *
 *     fmu_runner.exe DLL GUID RESOURCE_URI START STOP STEP VR,VR,... [VR=INT,VR=INT,...]
 *
 * The optional last argument sets Integer (or enumeration) start values on every instance
 * right after fmi2Instantiate (and again after fmi2Reset), e.g. the chassis' rough-ground class.
 *
 * loads DLL with LoadLibraryW (dlopen where built for Linux, for binaries of other
 * architectures run under qemu-user), finds the FMI 2.0 Co-Simulation functions and
 * runs these checks, each on fresh instances:
 *
 *   default           the experiment START..STOP in steps of STEP, every call fmi2OK;
 *   state             get, serialize, continue; set, continue; deserialize, set, continue: the
 *                     three continuations and the uninterrupted run agree bit for bit;
 *   reset             fmi2Reset after a finished run, then the same run again, bit-identical;
 *   bad_arguments     a wrong GUID, an unknown value reference, a NULL value array with a count
 *                     and a negative step size are refused;
 *   illegal_sequence  fmi2DoStep before initialization and fmi2SetupExperiment after it answer
 *                     fmi2Error.
 *
 * It prints "version <fmi2GetVersion()>", "outputs <hex bits of each double>" (the Real values
 * of the listed value references after the default experiment, exact, for the comparison with
 * linux64), "initial_state <hex bytes>" (the serialized FMU state right after initialization,
 * which the harness deserializes into the linux64 binary: a chassis state carries the
 * fingerprint of its terrain layers, so this proves the layers bit-identical) and one
 * "check <name> ok" or "check <name> FAIL <why>" line per check; exits 0 only
 * if every check passed. Types and signatures follow FMI 2.0.4 §2.1 (fmi2TypesPlatform.h,
 * fmi2FunctionTypes.h); this file declares them itself.
 */
#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef const char *(*GetVersionFn)(void);
typedef fmi2Component (*InstantiateFn)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef void (*FreeInstanceFn)(fmi2Component);
typedef fmi2Status (*SetupExperimentFn)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                        fmi2Boolean, fmi2Real);
typedef fmi2Status (*ComponentFn)(fmi2Component);
typedef fmi2Status (*GetRealFn)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetIntegerFn)(fmi2Component, const fmi2ValueReference *, size_t,
                                   const fmi2Integer *);
typedef fmi2Status (*DoStepFn)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*GetStateFn)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetStateFn)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*FreeStateFn)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SerializedSizeFn)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*SerializeFn)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
typedef fmi2Status (*DeserializeFn)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);

static struct {
    GetVersionFn getVersion;
    InstantiateFn instantiate;
    FreeInstanceFn freeInstance;
    SetupExperimentFn setupExperiment;
    ComponentFn enterInitializationMode;
    ComponentFn exitInitializationMode;
    ComponentFn terminate;
    ComponentFn reset;
    GetRealFn getReal;
    SetIntegerFn setInteger;
    DoStepFn doStep;
    GetStateFn getFMUstate;
    SetStateFn setFMUstate;
    FreeStateFn freeFMUstate;
    SerializedSizeFn serializedFMUstateSize;
    SerializeFn serializeFMUstate;
    DeserializeFn deSerializeFMUstate;
} fmi;

static struct {
    const char *guid;
    const char *resources;
    double start, stop, step;
    long steps;
    fmi2ValueReference *vrs;
    size_t count;
    /* Integer start values (the optional last argument). */
    fmi2ValueReference *set_vrs;
    fmi2Integer *set_values;
    size_t set_count;
} run;

static int failures = 0;
static int quiet_log = 0; /* the bad-argument checks provoke error messages on purpose */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    if (quiet_log) return;
    fprintf(stderr, "[%s] %s status %d: %s\n", name ? name : "?", category ? category : "?",
            (int)status, message ? message : "");
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void report(const char *check, const char *why) {
    if (why == NULL) {
        printf("check %s ok\n", check);
    } else {
        printf("check %s FAIL %s\n", check, why);
        failures++;
    }
    fflush(stdout);
}

/* `void (*)(void)` is the generic function pointer C compilers let one cast to and from
 * without a warning (-Wcast-function-type). */
typedef void (*AnyFunction)(void);

#ifdef _WIN32
typedef HMODULE Library;

static Library load(const char *path) {
    wchar_t wide[MAX_PATH];
    if (MultiByteToWideChar(CP_UTF8, 0, path, -1, wide, MAX_PATH) == 0) {
        fprintf(stderr, "bad DLL path %s\n", path);
        return NULL;
    }
    Library library = LoadLibraryW(wide);
    if (library == NULL) fprintf(stderr, "LoadLibraryW(%s) failed with error %lu\n", path, GetLastError());
    return library;
}

static AnyFunction symbol(Library library, const char *name) {
    FARPROC address = GetProcAddress(library, name);
    if (address == NULL) {
        fprintf(stderr, "the library does not export %s\n", name);
        exit(3);
    }
    return (AnyFunction)address;
}
#else
/* The same checks for a Linux binary of another architecture, run under qemu-user. */
typedef void *Library;

static Library load(const char *path) {
    Library library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) fprintf(stderr, "dlopen(%s) failed: %s\n", path, dlerror());
    return library;
}

static AnyFunction symbol(Library library, const char *name) {
    void *address = dlsym(library, name);
    if (address == NULL) {
        fprintf(stderr, "the library does not export %s\n", name);
        exit(3);
    }
    AnyFunction function;
    /* POSIX guarantees that a dlsym result converts to a function pointer. */
    memcpy(&function, &address, sizeof function);
    return function;
}
#endif

static fmi2Component instantiate(const char *name, const char *guid) {
    return fmi.instantiate(name, fmi2CoSimulation, guid, run.resources, &callbacks, 0, 0);
}

/* The Integer start values of the command line; 0 if accepted (or there are none). */
static int start_values(fmi2Component c) {
    if (run.set_count == 0) return 0;
    return fmi.setInteger(c, run.set_vrs, run.set_count, run.set_values) == fmi2OK ? 0 : -1;
}

/* Instantiate and initialize; NULL if a call failed. */
static fmi2Component initialized(const char *name) {
    fmi2Component c = instantiate(name, run.guid);
    if (c == NULL) return NULL;
    if (start_values(c) != 0 || fmi.setupExperiment(c, 0, 0.0, run.start, 1, run.stop) != fmi2OK ||
        fmi.enterInitializationMode(c) != fmi2OK || fmi.exitInitializationMode(c) != fmi2OK) {
        fmi.freeInstance(c);
        return NULL;
    }
    return c;
}

/* Steps first..last-1 of the experiment; 0 if every one answered fmi2OK. */
static int steps(fmi2Component c, long first, long last) {
    for (long i = first; i < last; i++) {
        if (fmi.doStep(c, run.start + (double)i * run.step, run.step, 0) != fmi2OK) return -1;
    }
    return 0;
}

static int outputs(fmi2Component c, double *values) {
    return fmi.getReal(c, run.vrs, run.count, values) == fmi2OK ? 0 : -1;
}

static int same_bits(const double *a, const double *b) {
    return memcmp(a, b, run.count * sizeof(double)) == 0;
}

/* Print the serialized state of `c` as "initial_state <hex>"; 0 if every call answered fmi2OK. */
static int print_state(fmi2Component c) {
    fmi2FMUstate state = NULL;
    size_t size = 0;
    fmi2Byte *bytes = NULL;
    int result = -1;
    if (fmi.getFMUstate(c, &state) != fmi2OK) return -1;
    if (fmi.serializedFMUstateSize(c, state, &size) == fmi2OK && size > 0 &&
        (bytes = malloc(size)) != NULL && fmi.serializeFMUstate(c, state, bytes, size) == fmi2OK) {
        printf("initial_state ");
        for (size_t i = 0; i < size; i++) printf("%02x", (unsigned)(unsigned char)bytes[i]);
        printf("\n");
        result = 0;
    }
    free(bytes);
    if (fmi.freeFMUstate(c, &state) != fmi2OK) result = -1;
    return result;
}

/* The default experiment; its outputs go to `values`. */
static void check_default(double *values) {
    fmi2Component c = initialized("default");
    if (c == NULL) {
        report("default", "instantiation or initialization did not answer fmi2OK");
        return;
    }
    const char *why = NULL;
    if (print_state(c) != 0) why = "serializing the initial FMU state did not answer fmi2OK";
    else if (steps(c, 0, run.steps) != 0) why = "a fmi2DoStep did not answer fmi2OK";
    else if (outputs(c, values) != 0) why = "fmi2GetReal did not answer fmi2OK";
    else if (fmi.terminate(c) != fmi2OK) why = "fmi2Terminate did not answer fmi2OK";
    fmi.freeInstance(c);
    printf("outputs");
    for (size_t i = 0; i < run.count; i++) {
        uint64_t bits;
        memcpy(&bits, &values[i], sizeof bits);
        printf(" %016llx", (unsigned long long)bits);
    }
    printf("\n");
    report("default", why);
}

static void check_state(const double *reference) {
    double *a = calloc(run.count, sizeof(double));
    double *b = calloc(run.count, sizeof(double));
    double *d = calloc(run.count, sizeof(double));
    fmi2Component c = initialized("state");
    const char *why = NULL;
    fmi2FMUstate saved = NULL, restored = NULL;
    fmi2Byte *bytes = NULL;
    size_t size = 0;
    long half = run.steps / 2;
    if (a == NULL || b == NULL || d == NULL || c == NULL) {
        why = "out of memory, or instantiation or initialization failed";
        goto done;
    }
    if (steps(c, 0, half) != 0) { why = "a step before the snapshot failed"; goto done; }
    if (fmi.getFMUstate(c, &saved) != fmi2OK) { why = "fmi2GetFMUstate"; goto done; }
    if (fmi.serializedFMUstateSize(c, saved, &size) != fmi2OK || size == 0) {
        why = "fmi2SerializedFMUstateSize";
        goto done;
    }
    bytes = malloc(size);
    if (bytes == NULL || fmi.serializeFMUstate(c, saved, bytes, size) != fmi2OK) {
        why = "fmi2SerializeFMUstate";
        goto done;
    }
    if (steps(c, half, run.steps) != 0 || outputs(c, a) != 0) { why = "continuation 1"; goto done; }
    if (fmi.setFMUstate(c, saved) != fmi2OK) { why = "fmi2SetFMUstate"; goto done; }
    if (steps(c, half, run.steps) != 0 || outputs(c, b) != 0) { why = "continuation 2"; goto done; }
    if (fmi.deSerializeFMUstate(c, bytes, size, &restored) != fmi2OK) {
        why = "fmi2DeSerializeFMUstate";
        goto done;
    }
    if (fmi.setFMUstate(c, restored) != fmi2OK) { why = "fmi2SetFMUstate (deserialized)"; goto done; }
    if (steps(c, half, run.steps) != 0 || outputs(c, d) != 0) { why = "continuation 3"; goto done; }
    if (!same_bits(a, reference)) why = "the run with a snapshot differs from the plain run";
    else if (!same_bits(b, reference)) why = "the continuation after fmi2SetFMUstate differs";
    else if (!same_bits(d, reference)) why = "the continuation from the deserialized state differs";
done:
    if (c != NULL) {
        if (saved != NULL && fmi.freeFMUstate(c, &saved) != fmi2OK && why == NULL)
            why = "fmi2FreeFMUstate";
        if (restored != NULL && fmi.freeFMUstate(c, &restored) != fmi2OK && why == NULL)
            why = "fmi2FreeFMUstate (deserialized)";
        fmi.freeInstance(c);
    }
    free(bytes);
    free(a);
    free(b);
    free(d);
    report("state", why);
}

static void check_reset(const double *reference) {
    double *again = calloc(run.count, sizeof(double));
    fmi2Component c = initialized("reset");
    const char *why = NULL;
    if (again == NULL || c == NULL) why = "out of memory, or instantiation or initialization failed";
    else if (steps(c, 0, run.steps) != 0) why = "a step of the first run failed";
    else if (fmi.reset(c) != fmi2OK) why = "fmi2Reset";
    else if (start_values(c) != 0 || fmi.setupExperiment(c, 0, 0.0, run.start, 1, run.stop) != fmi2OK ||
             fmi.enterInitializationMode(c) != fmi2OK ||
             fmi.exitInitializationMode(c) != fmi2OK)
        why = "initialization after fmi2Reset";
    else if (steps(c, 0, run.steps) != 0 || outputs(c, again) != 0) why = "the run after fmi2Reset";
    else if (!same_bits(again, reference)) why = "the run after fmi2Reset differs from the first";
    if (c != NULL) fmi.freeInstance(c);
    free(again);
    report("reset", why);
}

static void check_bad_arguments(void) {
    const char *why = NULL;
    double value = 0.0;
    quiet_log = 1;
    fmi2Component wrong = instantiate("wrong GUID", "{00000000-0000-0000-0000-000000000000}");
    if (wrong != NULL) {
        why = "fmi2Instantiate accepted a wrong GUID";
        fmi.freeInstance(wrong);
    }
    fmi2Component c = why == NULL ? initialized("bad arguments") : NULL;
    if (why == NULL && c == NULL) why = "instantiation or initialization failed";
    if (why == NULL) {
        fmi2ValueReference unknown = 0x7fffffffu;
        if (fmi.getReal(c, &unknown, 1, &value) != fmi2Error)
            why = "fmi2GetReal of an unknown value reference did not answer fmi2Error";
    }
    if (c != NULL) fmi.freeInstance(c);
    c = why == NULL ? initialized("null array") : NULL;
    if (why == NULL && c == NULL) why = "instantiation or initialization failed";
    if (why == NULL && fmi.getReal(c, run.vrs, 1, NULL) != fmi2Error)
        why = "fmi2GetReal into a NULL array did not answer fmi2Error";
    if (c != NULL) fmi.freeInstance(c);
    c = why == NULL ? initialized("negative step") : NULL;
    if (why == NULL && c == NULL) why = "instantiation or initialization failed";
    if (why == NULL && fmi.doStep(c, run.start, -run.step, 0) != fmi2Error)
        why = "fmi2DoStep with a negative step size did not answer fmi2Error";
    if (c != NULL) fmi.freeInstance(c);
    quiet_log = 0;
    report("bad_arguments", why);
}

static void check_illegal_sequence(void) {
    const char *why = NULL;
    quiet_log = 1;
    fmi2Component c = instantiate("step before init", run.guid);
    if (c == NULL) why = "fmi2Instantiate failed";
    else if (fmi.doStep(c, run.start, run.step, 0) != fmi2Error)
        why = "fmi2DoStep before initialization did not answer fmi2Error";
    if (c != NULL) fmi.freeInstance(c);
    c = why == NULL ? initialized("setup after init") : NULL;
    if (why == NULL && c == NULL) why = "instantiation or initialization failed";
    if (why == NULL && fmi.setupExperiment(c, 0, 0.0, run.start, 1, run.stop) != fmi2Error)
        why = "fmi2SetupExperiment after initialization did not answer fmi2Error";
    if (c != NULL) fmi.freeInstance(c);
    quiet_log = 0;
    report("illegal_sequence", why);
}

/* "VR=INT,VR=INT,...": the Integer start values; 0 if the list is well formed. */
static int parse_settings(const char *list) {
    size_t n = 1;
    for (const char *p = list; *p; p++) n += *p == ',';
    run.set_vrs = calloc(n, sizeof *run.set_vrs);
    run.set_values = calloc(n, sizeof *run.set_values);
    if (run.set_vrs == NULL || run.set_values == NULL) return -1;
    char *end = NULL;
    const char *p = list;
    for (size_t i = 0; i < n; i++) {
        run.set_vrs[i] = (fmi2ValueReference)strtoul(p, &end, 10);
        if (end == p || *end != '=') return -1;
        p = end + 1;
        run.set_values[i] = (fmi2Integer)strtol(p, &end, 10);
        if (end == p || (*end != ',' && *end != '\0')) return -1;
        p = end + (*end == ',');
    }
    run.set_count = n;
    return 0;
}

static fmi2ValueReference *parse_references(const char *list, size_t *count) {
    size_t n = 1;
    for (const char *p = list; *p; p++) n += *p == ',';
    fmi2ValueReference *vrs = calloc(n, sizeof *vrs);
    if (vrs == NULL) return NULL;
    char *end = NULL;
    const char *p = list;
    for (size_t i = 0; i < n; i++) {
        vrs[i] = (fmi2ValueReference)strtoul(p, &end, 10);
        if (end == p || (*end != ',' && *end != '\0')) {
            free(vrs);
            return NULL;
        }
        p = end + (*end == ',');
    }
    *count = n;
    return vrs;
}

int main(int argc, char **argv) {
    if (argc != 8 && argc != 9) {
        fprintf(stderr, "usage: %s DLL GUID RESOURCE_URI START STOP STEP VR,VR,... [VR=INT,...]\n",
                argv[0]);
        return 2;
    }
    Library dll = load(argv[1]);
    if (dll == NULL) return 3;
    fmi.getVersion = (GetVersionFn)symbol(dll, "fmi2GetVersion");
    fmi.instantiate = (InstantiateFn)symbol(dll, "fmi2Instantiate");
    fmi.freeInstance = (FreeInstanceFn)symbol(dll, "fmi2FreeInstance");
    fmi.setupExperiment = (SetupExperimentFn)symbol(dll, "fmi2SetupExperiment");
    fmi.enterInitializationMode = (ComponentFn)symbol(dll, "fmi2EnterInitializationMode");
    fmi.exitInitializationMode = (ComponentFn)symbol(dll, "fmi2ExitInitializationMode");
    fmi.terminate = (ComponentFn)symbol(dll, "fmi2Terminate");
    fmi.reset = (ComponentFn)symbol(dll, "fmi2Reset");
    fmi.getReal = (GetRealFn)symbol(dll, "fmi2GetReal");
    fmi.setInteger = (SetIntegerFn)symbol(dll, "fmi2SetInteger");
    fmi.doStep = (DoStepFn)symbol(dll, "fmi2DoStep");
    fmi.getFMUstate = (GetStateFn)symbol(dll, "fmi2GetFMUstate");
    fmi.setFMUstate = (SetStateFn)symbol(dll, "fmi2SetFMUstate");
    fmi.freeFMUstate = (FreeStateFn)symbol(dll, "fmi2FreeFMUstate");
    fmi.serializedFMUstateSize = (SerializedSizeFn)symbol(dll, "fmi2SerializedFMUstateSize");
    fmi.serializeFMUstate = (SerializeFn)symbol(dll, "fmi2SerializeFMUstate");
    fmi.deSerializeFMUstate = (DeserializeFn)symbol(dll, "fmi2DeSerializeFMUstate");

    run.guid = argv[2];
    run.resources = argv[3];
    run.start = strtod(argv[4], NULL);
    run.stop = strtod(argv[5], NULL);
    run.step = strtod(argv[6], NULL);
    run.vrs = parse_references(argv[7], &run.count);
    if (argc == 9 && parse_settings(argv[8]) != 0) {
        fprintf(stderr, "bad start values %s (VR=INT,VR=INT,...)\n", argv[8]);
        return 2;
    }
    if (run.vrs == NULL || !(run.step > 0.0) || !(run.stop > run.start)) {
        fprintf(stderr, "bad experiment or value references\n");
        return 2;
    }
    /* The same rounding as the linux64 run of the harness. */
    run.steps = (long)((run.stop - run.start) / run.step + 0.5);

    printf("version %s\n", fmi.getVersion());
    double *reference = calloc(run.count, sizeof(double));
    if (reference == NULL) return 4;
    check_default(reference);
    check_state(reference);
    check_reset(reference);
    check_bad_arguments();
    check_illegal_sequence();
    free(reference);
    free(run.vrs);
    free(run.set_vrs);
    free(run.set_values);
    /* The library stays loaded: the process ends here, and the system unloads it with it. */
    return failures == 0 ? 0 : 1;
}

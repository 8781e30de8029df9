/* A minimal FMI 2.0 co-simulation host: loads an extracted FMU's shared library, sets
 * start values, steps it on a fixed grid and prints the requested Real variables as CSV.
 *
 *   fmi2_host DIR MODEL_ID GUID STEP N [set:VR=VALUE ...] [text:VR=TEXT ...] [get:VR ...]
 *
 * One line per communication point (time first, %.17g), from t = 0 after initialization.
 * Exit status 0 on success, 1 on bad arguments, 2 if the FMU reports an error. The same
 * source builds on Linux (binaries/linux64/MODEL_ID.so through dlopen) and, cross-compiled with
 * MinGW-w64, on Windows (binaries/win64/MODEL_ID.dll, LoadLibrary; under Wine in the tests). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define BINARY "%s/binaries/win64/%s.dll"
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *find(void *library, const char *name)
{
    return (void *)GetProcAddress((HMODULE)library, name);
}
static void close_library(void *library) { FreeLibrary((HMODULE)library); }
static const char *load_error(void) { return "LoadLibrary failed"; }
#else
#include <dlfcn.h>
#define BINARY "%s/binaries/linux64/%s.so"
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *find(void *library, const char *name) { return dlsym(library, name); }
static void close_library(void *library) { dlclose(library); }
static const char *load_error(void) { return dlerror(); }
#endif

#include "fmi2Functions.h"

#define MAX_VARS 64

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    if (status == fmi2OK) return;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", instance, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

static void *symbol(void *library, const char *name) {
    void *f = find(library, name);
    if (!f) { fprintf(stderr, "missing symbol %s\n", name); exit(1); }
    return f;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s DIR MODEL_ID GUID STEP N [set:VR=VALUE] [get:VR]\n", argv[0]);
        return 1;
    }
    const char *dir = argv[1], *model = argv[2], *guid = argv[3];
    double h = atof(argv[4]);
    long n = atol(argv[5]);
    fmi2ValueReference set_vr[MAX_VARS], get_vr[MAX_VARS];
    fmi2Real set_value[MAX_VARS], got[MAX_VARS];
    fmi2ValueReference text_vr[MAX_VARS];
    fmi2String text_value[MAX_VARS];
    size_t n_set = 0, n_get = 0, n_text = 0;
    for (int i = 6; i < argc && n_set < MAX_VARS && n_get < MAX_VARS && n_text < MAX_VARS;
         i++) {
        unsigned vr; double value; int at = 0;
        if (sscanf(argv[i], "set:%u=%lf", &vr, &value) == 2) {
            set_vr[n_set] = vr; set_value[n_set++] = value;
        } else if (sscanf(argv[i], "text:%u=%n", &vr, &at) == 1 && at > 0) {
            text_vr[n_text] = vr; text_value[n_text++] = argv[i] + at;
        } else if (sscanf(argv[i], "get:%u", &vr) == 1) {
            get_vr[n_get++] = vr;
        } else {
            fprintf(stderr, "bad argument %s\n", argv[i]);
            return 1;
        }
    }
    char path[4096], resources[4096];
    snprintf(path, sizeof path, BINARY, dir, model);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    void *library = open_library(path);
    if (!library) { fprintf(stderr, "dlopen %s: %s\n", path, load_error()); return 2; }

    fmi2InstantiateTYPE *instantiate = symbol(library, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = symbol(library, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = symbol(library, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave = symbol(library, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = symbol(library, "fmi2SetReal");
    fmi2SetStringTYPE *set_string = symbol(library, "fmi2SetString");
    fmi2GetRealTYPE *get_real = symbol(library, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = symbol(library, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = symbol(library, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = symbol(library, "fmi2FreeInstance");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("host", fmi2CoSimulation, guid, resources, &callbacks,
                                  fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 2; }
    int ok = setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) <= fmi2Warning
          && enter(c) <= fmi2Warning
          && (n_set == 0 || set_real(c, set_vr, n_set, set_value) <= fmi2Warning)
          && (n_text == 0 || set_string(c, text_vr, n_text, text_value) <= fmi2Warning)
          && leave(c) <= fmi2Warning;
    for (long k = 0; ok && k <= n; k++) {
        double t = k * h;
        if (k > 0) ok = do_step(c, (k - 1) * h, h, fmi2True) <= fmi2Warning;
        if (ok && n_get) ok = get_real(c, get_vr, n_get, got) <= fmi2Warning;
        if (!ok) break;
        printf("%.17g", t);
        for (size_t i = 0; i < n_get; i++) printf(",%.17g", got[i]);
        printf("\n");
    }
    if (ok) terminate(c);
    free_instance(c);
    /* pythonfmu finalizes the Python interpreter it started from an exit-time destructor
     * of its library, by which time the destructors of the extension libraries Python
     * loaded (numpy's and scipy's BLAS) may have run: Py_Finalize then corrupts the heap
     * and the host crashes on exit. Its exported hook finalizes Python now instead. */
    fflush(stdout);
    void (*finalize)(void) = (void (*)(void))find(library, "finalizePythonInterpreter");
    if (finalize) finalize();
    close_library(library);
    return ok ? 0 : 2;
}

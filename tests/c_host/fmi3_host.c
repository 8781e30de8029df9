/* A minimal FMI 3.0 co-simulation host, the FMI 3.0 twin of fmi2_host.c (same arguments, same
 * output): loads an extracted FMU's shared library, sets start values, steps it on a fixed
 * grid and prints the requested Float64 variables as CSV.
 *
 *   fmi3_host DIR MODEL_ID TOKEN STEP N [set:VR=VALUE ...] [text:VR=TEXT ...] [get:VR ...]
 *
 * Linux: binaries/x86_64-linux/MODEL_ID.so through dlopen; Windows (cross-compiled with
 * MinGW-w64, under Wine in the tests): binaries/x86_64-windows/MODEL_ID.dll, LoadLibrary.
 * Exit status 0 on success, 1 on bad arguments, 2 if the FMU reports an error. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define BINARY "%s/binaries/x86_64-windows/%s.dll"
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *find(void *library, const char *name)
{
    return (void *)GetProcAddress((HMODULE)library, name);
}
static void close_library(void *library) { FreeLibrary((HMODULE)library); }
#else
#include <dlfcn.h>
#define BINARY "%s/binaries/x86_64-linux/%s.so"
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *find(void *library, const char *name) { return dlsym(library, name); }
static void close_library(void *library) { dlclose(library); }
#endif

#include "fmi3Functions.h"

#define MAX_VARS 64

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    if (status != fmi3OK) fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

static void *symbol(void *library, const char *name) {
    void *f = find(library, name);
    if (!f) { fprintf(stderr, "missing symbol %s\n", name); exit(1); }
    return f;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s DIR MODEL_ID TOKEN STEP N [set:VR=VALUE] [get:VR]\n", argv[0]);
        return 1;
    }
    const char *dir = argv[1], *model = argv[2], *token = argv[3];
    double h = atof(argv[4]);
    long n = atol(argv[5]);
    fmi3ValueReference set_vr[MAX_VARS], get_vr[MAX_VARS], text_vr[MAX_VARS];
    fmi3Float64 set_value[MAX_VARS], got[MAX_VARS];
    fmi3String text_value[MAX_VARS];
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
    char path[4096];
    snprintf(path, sizeof path, BINARY, dir, model);
    void *library = open_library(path);
    if (!library) { fprintf(stderr, "cannot load %s\n", path); return 2; }

    fmi3InstantiateCoSimulationTYPE *instantiate = symbol(library, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter = symbol(library, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *leave = symbol(library, "fmi3ExitInitializationMode");
    fmi3SetFloat64TYPE *set_float = symbol(library, "fmi3SetFloat64");
    fmi3SetStringTYPE *set_string = symbol(library, "fmi3SetString");
    fmi3GetFloat64TYPE *get_float = symbol(library, "fmi3GetFloat64");
    fmi3DoStepTYPE *do_step = symbol(library, "fmi3DoStep");
    fmi3TerminateTYPE *terminate = symbol(library, "fmi3Terminate");
    fmi3FreeInstanceTYPE *free_instance = symbol(library, "fmi3FreeInstance");

    fmi3Instance c = instantiate("host", token, NULL, fmi3False, fmi3False, fmi3False, fmi3False,
                                 NULL, 0, NULL, logger, NULL);
    if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); return 2; }
    int ok = (n_set == 0 || set_float(c, set_vr, n_set, set_value, n_set) <= fmi3Warning)
          && (n_text == 0 || set_string(c, text_vr, n_text, text_value, n_text) <= fmi3Warning)
          && enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) <= fmi3Warning
          && leave(c) <= fmi3Warning;
    for (long k = 0; ok && k <= n; k++) {
        fmi3Boolean event, stop, early;
        fmi3Float64 reached;
        if (k > 0)
            ok = do_step(c, (k - 1) * h, h, fmi3True, &event, &stop, &early, &reached)
                 <= fmi3Warning;
        if (ok && n_get) ok = get_float(c, get_vr, n_get, got, n_get) <= fmi3Warning;
        if (!ok) break;
        printf("%.17g", k * h);
        for (size_t i = 0; i < n_get; i++) printf(",%.17g", got[i]);
        printf("\n");
    }
    if (ok) terminate(c);
    free_instance(c);
    fflush(stdout);
    close_library(library);
    return ok ? 0 : 2;
}

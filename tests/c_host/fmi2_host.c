/*
 * A minimal FMI 2.0 co-simulation host in C, for the tests.
 *
 *   fmi2_host UNZIPPED_FMU MODEL_IDENTIFIER STEPS STEP_SIZE [VR=VALUE ...] -- [VR ...]
 *
 * Loads binaries/linux64/MODEL_IDENTIFIER.so with dlopen (on Windows,
 * binaries/win64/MODEL_IDENTIFIER.dll with LoadLibrary) and runs
 * instantiate, setupExperiment, enter/exit initialisation (the VR=VALUE
 * Reals are set in initialisation mode), STEPS doStep calls, terminate and
 * freeInstance, with the GUID of UNZIPPED_FMU/modelDescription.xml.  After the
 * last step it prints "VR VALUE" for each requested Real.  Exit status 0 when
 * every call returned fmi2OK or fmi2Warning.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "guid.h"
#include "library.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    (void)category;
    va_start(args, message);
    fprintf(stderr, "[%s %d] ", instance, (int)status);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

#define CHECK(call)                                                        \
    do {                                                                   \
        fmi2Status s_ = (call);                                            \
        if (s_ > fmi2Warning) {                                            \
            fprintf(stderr, "%s returned %d\n", #call, (int)s_);           \
            return 1;                                                      \
        }                                                                  \
    } while (0)

int main(int argc, char **argv) {
    char uri[4200], guid[128];
    Library library;
    int i, k, status, separator = argc;
    long steps;
    double h;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c;

    if ((status = open_fmu(argc, argv, FMI2_PLATFORM, &steps, &h, &library)) != 0) return status;
    {
        BIND(fmi2InstantiateTYPE, fmi2Instantiate)
        BIND(fmi2SetupExperimentTYPE, fmi2SetupExperiment)
        BIND(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode)
        BIND(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode)
        BIND(fmi2SetRealTYPE, fmi2SetReal)
        BIND(fmi2GetRealTYPE, fmi2GetReal)
        BIND(fmi2DoStepTYPE, fmi2DoStep)
        BIND(fmi2TerminateTYPE, fmi2Terminate)
        BIND(fmi2FreeInstanceTYPE, fmi2FreeInstance)

        snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
        if (!read_guid(argv[1], "guid", guid, sizeof guid)) {
            fprintf(stderr, "no guid in %s/modelDescription.xml\n", argv[1]);
            return 1;
        }
        c = fmi2Instantiate(argv[2], fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2True);
        if (!c) {
            fprintf(stderr, "fmi2Instantiate failed\n");
            return 1;
        }
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(fmi2EnterInitializationMode(c));
        for (i = 5; i < argc; i++) {
            fmi2ValueReference vr;
            fmi2Real value;
            if (strcmp(argv[i], "--") == 0) {
                separator = i;
                break;
            }
            vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
            value = strtod(strchr(argv[i], '=') + 1, NULL);
            CHECK(fmi2SetReal(c, &vr, 1, &value));
        }
        CHECK(fmi2ExitInitializationMode(c));
        for (k = 0; k < steps; k++) CHECK(fmi2DoStep(c, k * h, h, fmi2True));
        for (i = separator + 1; i < argc; i++) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
            fmi2Real value;
            CHECK(fmi2GetReal(c, &vr, 1, &value));
            printf("%u %.17g\n", vr, value);
        }
        CHECK(fmi2Terminate(c));
        fmi2FreeInstance(c);
    }
    return 0;
}

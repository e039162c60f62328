/*
 * A minimal FMI 3.0 co-simulation host in C, for the tests: fmi2_host.c's
 * calling sequence in FMI 3.0's functions.
 *
 *   fmi3_host UNZIPPED_FMU MODEL_IDENTIFIER STEPS STEP_SIZE [VR=VALUE ...] -- [VR ...]
 *
 * Loads binaries/<platform tuple>/MODEL_IDENTIFIER.<so|dll> (x86_64-linux,
 * aarch64-linux or x86_64-windows, as the host itself is built) and runs
 * fmi3InstantiateCoSimulation with the instantiation token of
 * UNZIPPED_FMU/modelDescription.xml, enter/exit initialisation (the VR=VALUE
 * Float64s are set in initialisation mode), STEPS fmi3DoStep calls,
 * terminate and free.  After the last step it prints "VR VALUE" for each
 * requested Float64.  Exit status 0 when every call returned fmi3OK or
 * fmi3Warning, and every step reached its end.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "guid.h"
#include "library.h"

static void log_message(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category,
                        fmi3String message) {
    fprintf(stderr, "[%s %d %s] %s\n", (const char *)environment, (int)status, category, message);
}

#define CHECK(call)                                                        \
    do {                                                                   \
        fmi3Status s_ = (call);                                            \
        if (s_ > fmi3Warning) {                                            \
            fprintf(stderr, "%s returned %d\n", #call, (int)s_);           \
            return 1;                                                      \
        }                                                                  \
    } while (0)

int main(int argc, char **argv) {
    char resources[4200], token[128];
    Library library;
    int i, k, status, separator = argc;
    long steps;
    double h;
    fmi3Instance c;

    if ((status = open_fmu(argc, argv, FMI3_PLATFORM, &steps, &h, &library)) != 0) return status;
    {
        BIND(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation)
        BIND(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode)
        BIND(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode)
        BIND(fmi3SetFloat64TYPE, fmi3SetFloat64)
        BIND(fmi3GetFloat64TYPE, fmi3GetFloat64)
        BIND(fmi3DoStepTYPE, fmi3DoStep)
        BIND(fmi3TerminateTYPE, fmi3Terminate)
        BIND(fmi3FreeInstanceTYPE, fmi3FreeInstance)

        snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
        if (!read_guid(argv[1], "instantiationToken", token, sizeof token)) {
            fprintf(stderr, "no instantiationToken in %s/modelDescription.xml\n", argv[1]);
            return 1;
        }
        c = fmi3InstantiateCoSimulation(argv[2], token, resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                                        argv[2], log_message, NULL);
        if (!c) {
            fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
            return 1;
        }
        for (i = 5; i < argc && strcmp(argv[i], "--") != 0; i++) {}
        separator = i;
        CHECK(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0));
        for (i = 5; i < separator; i++) {
            fmi3ValueReference vr = (fmi3ValueReference)strtoul(argv[i], NULL, 10);
            fmi3Float64 value = strtod(strchr(argv[i], '=') + 1, NULL);
            CHECK(fmi3SetFloat64(c, &vr, 1, &value, 1));
        }
        CHECK(fmi3ExitInitializationMode(c));
        for (k = 0; k < steps; k++) {
            fmi3Boolean event, terminate, early;
            fmi3Float64 t = k * h, reached;
            CHECK(fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &reached));
            if (early || terminate || reached != t + h) {
                fprintf(stderr, "step %d ended at %.17g, not %.17g\n", k, reached, t + h);
                return 1;
            }
        }
        for (i = separator + 1; i < argc; i++) {
            fmi3ValueReference vr = (fmi3ValueReference)strtoul(argv[i], NULL, 10);
            fmi3Float64 value;
            CHECK(fmi3GetFloat64(c, &vr, 1, &value, 1));
            printf("%u %.17g\n", vr, value);
        }
        CHECK(fmi3Terminate(c));
        fmi3FreeInstance(c);
    }
    return 0;
}

/*
 * An FMI 2.0 host in C that calls every doStep from a thread of its own, for the tests.
 *
 *   thread_host MODEL_IDENTIFIER STEPS UNZIPPED_FMU [UNZIPPED_FMU ...]
 *
 * For each unpacked FMU in turn it loads the binary, instantiates and
 * initialises the FMU in the main thread, runs STEPS steps of 1 ms, each on
 * a new thread that exits after its step (as a thread pool that replaces its
 * threads does), then frees the instance and unloads the binary.  The first
 * step's thread lingers until the binary is unloaded, and exits after it.  After each
 * FMU it prints "python-thread-states N": how many thread states CPython,
 * which the FMU's binary loaded into this process, holds.  Linux only.
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "guid.h"

typedef struct {
    fmi2DoStepTYPE *do_step;
    fmi2Component component;
    double t;
    fmi2Status status;
} Step;

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t changed = PTHREAD_COND_INITIALIZER;
static int stepped, unloaded; /* the lingering thread's step is done; the binary is unloaded */

static void set_and_wait(int *set, int *wait_for) {
    pthread_mutex_lock(&lock);
    if (set) *set = 1;
    pthread_cond_broadcast(&changed);
    while (wait_for && !*wait_for) pthread_cond_wait(&changed, &lock);
    pthread_mutex_unlock(&lock);
}

static void *step_on_this_thread(void *argument) {
    Step *step = argument;
    step->status = step->do_step(step->component, step->t, 1e-3, fmi2True);
    return NULL;
}

static void *step_and_linger(void *argument) {
    step_on_this_thread(argument);
    set_and_wait(&stepped, &unloaded);
    return NULL;
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env, (void)category;
    fprintf(stderr, "[%s %d] %s\n", instance, (int)status, message);
}

/* The thread states of CPython's main interpreter, counted with the GIL held. */
static int python_thread_states(void) {
    void *(*main_interpreter)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyInterpreterState_Main");
    void *(*head)(void *) = (void *(*)(void *))dlsym(RTLD_DEFAULT, "PyInterpreterState_ThreadHead");
    void *(*next)(void *) = (void *(*)(void *))dlsym(RTLD_DEFAULT, "PyThreadState_Next");
    int (*ensure)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
    void (*release)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "PyGILState_Release");
    int n = 0, gil;
    void *state;
    if (!main_interpreter || !head || !next || !ensure || !release) return -1;
    gil = ensure();
    for (state = head(main_interpreter()); state; state = next(state)) n++;
    release(gil);
    return n;
}

static int run(const char *folder, const char *identifier, long steps) {
    char path[4096], uri[4200], guid[128];
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    void *library;
    fmi2Component c;
    pthread_t lingering;
    long k;
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", folder, identifier);
    snprintf(uri, sizeof uri, "file://%s/resources", folder);
    if (!(library = dlopen(path, RTLD_NOW | RTLD_LOCAL)) || !read_guid(folder, "guid", guid, sizeof guid)) {
        fprintf(stderr, "cannot load %s: %s\n", path, library ? "no guid" : dlerror());
        return 0;
    }
    {
        fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)dlsym(library, "fmi2Instantiate");
        fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(
            library, "fmi2EnterInitializationMode");
        fmi2ExitInitializationModeTYPE *exit_ = (fmi2ExitInitializationModeTYPE *)dlsym(
            library, "fmi2ExitInitializationMode");
        fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)dlsym(library, "fmi2FreeInstance");
        Step step = {(fmi2DoStepTYPE *)dlsym(library, "fmi2DoStep"), NULL, 0.0, fmi2OK};
        if (!(c = instantiate(identifier, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False))
            || enter(c) > fmi2Warning || exit_(c) > fmi2Warning) {
            fprintf(stderr, "%s: instantiation or initialisation failed\n", folder);
            return 0;
        }
        step.component = c;
        stepped = unloaded = 0;
        if (pthread_create(&lingering, NULL, step_and_linger, &step) != 0) return 0;
        set_and_wait(NULL, &stepped);
        for (k = 1; k < steps && step.status <= fmi2Warning; k++) {
            pthread_t thread;
            step.t = k * 1e-3;
            if (pthread_create(&thread, NULL, step_on_this_thread, &step) != 0) return 0;
            pthread_join(thread, NULL);
        }
        free_instance(c);
        if (step.status > fmi2Warning) {
            fprintf(stderr, "%s: fmi2DoStep at step %ld returned %d\n", folder, k, (int)step.status);
            return 0;
        }
    }
    dlclose(library);
    set_and_wait(&unloaded, NULL);
    pthread_join(lingering, NULL);
    printf("python-thread-states %d\n", python_thread_states());
    fflush(stdout);
    return 1;
}

int main(int argc, char **argv) {
    int i;
    if (argc < 4) {
        fprintf(stderr, "usage: %s MODEL_IDENTIFIER STEPS UNZIPPED_FMU [UNZIPPED_FMU ...]\n", argv[0]);
        return 2;
    }
    for (i = 3; i < argc; i++)
        if (!run(argv[i], argv[1], strtol(argv[2], NULL, 10))) return 1;
    return 0;
}

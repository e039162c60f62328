/*
 * The pythonfmu FMUs' binary: pythonfmu's own library, loaded from beside the binary (INNER_NAME), and the
 * workaround of its exit-time use-after-free (see status_shim.c).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#include "shim.h"

InnerApi inner;

static void *inner_library;
static void (*inner_finalize)(void);

/* Once: at process exit (atexit, see the top) and again when this copy is unloaded. */
static void finalize_inner(void) {
    void (*finalize)(void) = inner_finalize;
    inner_finalize = NULL;
    if (finalize) finalize();
}

/* pythonfmu's library goes with this copy of the shim.  A host unloads the shim with each FMU it frees (fmpy
   does), and loads it again from each FMU it unpacks: pythonfmu's library would otherwise stay loaded, one copy
   for each (280 kB of memory an instance). */
__attribute__((destructor)) static void unload_inner(void) {
    finalize_inner();
    if (inner_library) dlclose(inner_library);
    inner_library = NULL;
}

int load_inner(void) {
    void *library;
    Dl_info self;
    char path[4096];
    char *slash;
    if (inner_library) return 1;
    if (!dladdr((void *)&load_inner, &self) || !self.dli_fname) return fail("the shim cannot find itself");
    strncpy(path, self.dli_fname, sizeof path - sizeof INNER_NAME - 1);
    path[sizeof path - sizeof INNER_NAME - 1] = '\0';
    slash = strrchr(path, '/');
    strcpy(slash ? slash + 1 : path, INNER_NAME);
    library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) return fail("cannot load " INNER_NAME " beside the FMU binary: %s", dlerror());
#define BIND(name) *(void **)&inner.name = dlsym(library, #name); \
    if (!inner.name) { dlclose(library); return fail(INNER_NAME " lacks " #name); }
    FMI2_API(BIND)
#undef BIND
    inner_library = library;
    *(void **)&inner_finalize = dlsym(library, "finalizePythonInterpreter");
    if (inner_finalize) atexit(finalize_inner);
    return 1;
}

/* pythonfmu passes the messages Python logged on to the host at the end of each of its calls: a call that
   does nothing else makes it pass them on now. */
void pass_on_messages(fmi2Component component) {
    inner.fmi2GetReal(component, NULL, 0, NULL);
}

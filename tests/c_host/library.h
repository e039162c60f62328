/* The test hosts' loading of an FMU's binary: dlopen, or LoadLibrary on Windows, and the platform folders. */
#ifndef QUADCOSIM_TEST_LIBRARY_H
#define QUADCOSIM_TEST_LIBRARY_H

#include <stdio.h>
#include <stdlib.h>

#ifdef _WIN32
#include <windows.h>
#define FMI2_PLATFORM "win64"
#define FMI3_PLATFORM "x86_64-windows"
#define SUFFIX ".dll"
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *find(Library library, const char *name) { return (void *)GetProcAddress(library, name); }
static const char *load_error(void) { return "LoadLibrary failed"; }
#else
#include <dlfcn.h>
#define FMI2_PLATFORM "linux64"
#if defined(__aarch64__)
#define FMI3_PLATFORM "aarch64-linux"
#else
#define FMI3_PLATFORM "x86_64-linux"
#endif
#define SUFFIX ".so"
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *find(Library library, const char *name) { return dlsym(library, name); }
static const char *load_error(void) { return dlerror(); }
#endif

/* The hosts' arguments, UNZIPPED_FMU MODEL_IDENTIFIER STEPS STEP_SIZE ..., read, and the FMU's binary for
   `platform` loaded: 0, or the host's exit status after a message (2: too few arguments, 1: no binary). */
static inline int open_fmu(int argc, char **argv, const char *platform, long *steps, double *h, Library *library) {
    char path[4096];
    if (argc < 5) {
        fprintf(stderr, "usage: %s UNZIPPED_FMU MODEL_IDENTIFIER STEPS STEP_SIZE [VR=VALUE ...] -- [VR ...]\n",
                argv[0]);
        return 2;
    }
    *steps = strtol(argv[3], NULL, 10);
    *h = strtod(argv[4], NULL);
    snprintf(path, sizeof path, "%s/binaries/%s/%s" SUFFIX, argv[1], platform, argv[2]);
    *library = open_library(path);
    if (!*library) {
        fprintf(stderr, "cannot load %s: %s\n", path, load_error());
        return 1;
    }
    return 0;
}

/* A function of the library, or a message and exit status 1 from the caller. */
#define BIND(type, name)                                                   \
    type *name = (type *)find(library, #name);                             \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 1; }

#endif

/* The test hosts' loading of an FMU's binary: dlopen, or LoadLibrary on Windows, and the platform folders. */
#ifndef QUADCOSIM_TEST_LIBRARY_H
#define QUADCOSIM_TEST_LIBRARY_H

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

/* A function of the library, or a message and exit status 1 from the caller. */
#define BIND(type, name)                                                   \
    type *name = (type *)find(library, #name);                             \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 1; }

#endif

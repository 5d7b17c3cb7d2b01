/*
 * host.h - what the tests' C hosts fmi_host.c and me_host.c share: the FMI logger they give the FMUs
 * (every message to stderr), the start values of the command line, and loading the extracted FMU's
 * binary with the file: URI of its resources folder.
 */
#ifndef TEST_HOST_H
#define TEST_HOST_H

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "", (int)status, category ? category : "", text);
}

/* file:// URI of `path` (RFC 8089/3986): every byte but unreserved ones and '/' percent-encoded */
static void file_uri(const char *path, char *uri, size_t size)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t j = (size_t)snprintf(uri, size, "file://");
    for (const unsigned char *p = (const unsigned char *)path; *p && j + 4 < size; p++) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
            strchr("-._~/", *p)) {
            uri[j++] = (char)*p;
        } else {
            uri[j++] = '%';
            uri[j++] = hex[*p >> 4];
            uri[j++] = hex[*p & 15];
        }
    }
    uri[j] = '\0';
}

/* "vr=value,..." into vr[] and value[] (at most max); their number, or -1 if one has no '=' */
static long parse_starts(const char *text, fmi2ValueReference *vr, double *value, size_t max)
{
    long n = 0;
    char *copy = strdup(text), *save = NULL;
    for (char *p = strtok_r(copy, ",", &save); p && (size_t)n < max; p = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(p, '=');
        if (!eq) {
            n = -1;
            break;
        }
        vr[n] = (fmi2ValueReference)strtoul(p, NULL, 10);
        value[n++] = atof(eq + 1);
    }
    free(copy);
    return n;
}

/* The binary of the FMU extracted in `dir` (NULL: said on stderr), its path (of PATH_SIZE bytes) and its
   resources' URI (of `size` bytes) */
#define PATH_SIZE 4096
static void *open_fmu(const char *dir, const char *id, char *path, char *uri, size_t size)
{
    char resources[PATH_SIZE + 16];
    snprintf(path, PATH_SIZE, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "%s/resources", dir);
    file_uri(resources, uri, size);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
    return lib;
}

#endif

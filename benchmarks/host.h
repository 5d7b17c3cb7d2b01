/*
 * host.h - what the benchmarks' C hosts share (instance_cost.c, pair_host.c): the FMI logger they give
 * the FMUs (messages worse than OK to stderr) and a monotonic clock.
 */
#ifndef BENCHMARK_HOST_H
#define BENCHMARK_HOST_H

#include <stdarg.h>
#include <stdio.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    if (status == fmi2OK) return;
    char text[8192];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s] %d %s: %s\n", name ? name : "", (int)status, category ? category : "", text);
}

/* seconds of CLOCK_MONOTONIC */
static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#endif

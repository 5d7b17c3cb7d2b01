/*
 * log.c - the front's messages to the host: log categories, the '%' escape the printf-like
 * FMI logger needs, the front's own messages (front_log) and the logger the bridge calls with
 * the slave's (bridge_logger), which also reads the slave's status and time.
 */
#include "front.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* -- logging ------------------------------------------------------------------------------- */

int category_index(const char *category)
{
    for (size_t i = 0; category && i < N_CATEGORIES; i++) {
        if (strcmp(category, FRONT_LOG_CATEGORIES[i]) == 0) return (int)i;
    }
    return -1;
}

static int wants_message(const component *c, fmi2Status status, const char *category)
{
    /* warnings and worse explain a status the host receives: always passed on */
    if (status != fmi2OK) return 1;
    if (!c->logging_on) return 0;
    int all = category_index("logAll");
    int i = category_index(category);
    return (all >= 0 && (c->categories & (1u << all))) || (i >= 0 && (c->categories & (1u << i)));
}

/* The FMI logger is printf-like: a literal '%' in a message is passed on as "%%". */
static void escape_percent(const char *in, char *out)
{
    size_t j = 0;
    for (size_t i = 0; in[i]; i++) {
        if (in[i] == '%') out[j++] = '%';
        out[j++] = in[i];
    }
    out[j] = '\0';
}

/* A message to the host's logger, whole, however long. */
void host_log(const fmi2CallbackFunctions *host, const char *name, fmi2Status status,
                     const char *category, const char *message)
{
    char small[2 * MESSAGE_SIZE];
    size_t need = 2 * strlen(message) + 1;
    char *escaped = need <= sizeof small ? small : malloc(need);
    if (!escaped) { /* no memory for the escape: the message without its '%' */
        host->logger(host->componentEnvironment, name, status, category, "%s", message);
        return;
    }
    escape_percent(message, escaped);
    host->logger(host->componentEnvironment, name, status, category, escaped);
    if (escaped != small) free(escaped);
}

static const char *status_category(fmi2Status status)
{
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

__attribute__((format(printf, 3, 4)))
void front_log(component *c, fmi2Status status, const char *format, ...)
{
    char message[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (wants_message(c, status, status_category(status))) {
        host_log(&c->host, c->name, status, status_category(status), message);
    }
}

/* The logger the bridge calls with the slave's messages. */
void bridge_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                          fmi2String category, fmi2String message, ...)
{
    component *c = (component *)env;
    (void)name;
    if (!message) message = "";
    if (category && strcmp(category, FRONT_CHANNEL) == 0) {
        char *end = NULL;
        double t = strtod(message, &end);
        if (end != message && isfinite(t)) {
            c->slave_time = t;
            c->slave_time_reported = 1;
        }
        return;
    }
    if (status > c->call_status && status <= fmi2Fatal) c->call_status = status;
    if (wants_message(c, status, category)) host_log(&c->host, c->name, status, category, message);
}

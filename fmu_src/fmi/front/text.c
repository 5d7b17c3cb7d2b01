/*
 * text.c - the front's small helpers of text and files, used across it: whether a path is a
 * file or a folder, reading a small regular file without blocking on anything else, appending to
 * a message in a fixed buffer, and the shortest text of a Real that reads back as it (real_text,
 * for messages that name a value).  It calls no other file.
 */
#include "front.h"

#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

int is_dir(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

long read_regular(const char *path, char *buf, size_t size)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return -1;
    struct stat st;
    long n = -1;
    if (fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) {
        ssize_t got = read(fd, buf, size - 1);
        n = got < 0 ? -1 : (long)got;
        buf[n < 0 ? 0 : n] = '\0';
    }
    close(fd);
    return n;
}

void append(char *buffer, size_t size, const char *format, ...)
{
    size_t used = strlen(buffer);
    if (used + 1 >= size) return;
    va_list args;
    va_start(args, format);
    vsnprintf(buffer + used, size - used, format, args);
    va_end(args);
}

/* The shortest text that reads back as `v` (like Python's repr), in `buf` of REAL_TEXT bytes. */
const char *real_text(double v, char *buf)
{
    if (!isfinite(v)) {
        snprintf(buf, REAL_TEXT, "%s", isnan(v) ? "nan" : v > 0 ? "inf" : "-inf");
        return buf;
    }
    /* the fewest significant digits that read back as v, then Python's layout: positional for decimal
       exponents from -4 to 15 (with ".0" where it is whole), scientific beyond */
    int digits = 1;
    char e[REAL_TEXT];
    for (; digits < 17; digits++) {
        snprintf(e, sizeof e, "%.*e", digits - 1, v);
        if (strtod(e, NULL) == v) break;
    }
    snprintf(e, sizeof e, "%.*e", digits - 1, v);
    int exponent = atoi(strchr(e, 'e') + 1);
    if (exponent < -4 || exponent >= 16) {
        char mantissa[REAL_TEXT];
        snprintf(mantissa, sizeof mantissa, "%.*s", (int)(strchr(e, 'e') - e), e);
        snprintf(buf, REAL_TEXT, "%se%c%02d", mantissa, exponent < 0 ? '-' : '+', abs(exponent));
        return buf;
    }
    int decimals = digits - 1 - exponent;
    snprintf(buf, REAL_TEXT, "%.*f", decimals > 0 ? decimals : 0, v);
    if (decimals <= 0) append(buf, REAL_TEXT, ".0");
    return buf;
}

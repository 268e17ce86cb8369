/* The fmi2CallbackLogger given to every FMU: formats the printf-style message and hands the
   text to Rust. The component environment is a struct log_env owned by the Rust instance. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*log_sink)(void *data, const char *instance, int status, const char *category,
                         const char *message);

struct log_env {
    log_sink sink;
    void *data;
};

void fmi_import_logger(void *environment, const char *instance, int status, const char *category,
                       const char *format, ...) {
    struct log_env *env = (struct log_env *)environment;
    if (env == NULL || env->sink == NULL) return;
    if (format == NULL) {
        env->sink(env->data, instance, status, category, "");
        return;
    }
    char buffer[1024];
    char *text = buffer;
    va_list args, again;
    va_start(args, format);
    va_copy(again, args);
    int needed = vsnprintf(buffer, sizeof buffer, format, args);
    va_end(args);
    if (needed < 0) {
        text = (char *)format; /* unformattable: pass the raw text */
    } else if ((size_t)needed >= sizeof buffer) {
        char *large = (char *)malloc((size_t)needed + 1);
        if (large != NULL) {
            vsnprintf(large, (size_t)needed + 1, format, again);
            text = large;
        }
    }
    va_end(again);
    env->sink(env->data, instance, status, category, text);
    if (text != buffer && text != format) free(text);
}

/*
 * cli.c - main() of a simulator executable built from a generated model.c.
 *
 * Parses the options (--name value or --name=value), applies --param
 * overrides to a copy of the parameter defaults (only FREE parameters may be
 * set), then runs mdlc_sim_run on mdlc_generated_model with a CSV writer.
 * Exit status: 0 success (also --help and --list-vars), 1 bad command line
 * or parameter, 2 the simulation failed (the CSV keeps the rows written).
 *
 * Signals: SIGXFSZ is ignored (a file-size limit then fails the write with
 * EFBIG, reported like a full disk); SIGINT, SIGTERM and SIGHUP, which the
 * CSV writer holds off while it writes a row, print what the file holds and
 * then end the process by the same signal, as the default action would.
 */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <unistd.h>

#include "mdlc_csv.h"
#include "mdlc_report.h"
#include "mdlc_sim.h"

enum {
    O_START, O_STOP, O_INTERVAL, O_TOL, O_SOLVER, O_STEP, /* numbers up to O_TOL, and O_STEP */
    O_PARAM, O_OUTPUT, O_QUIET, O_LIST, O_HELP, O_STATS, O_VARS
};
static const struct {
    const char *name;
    int has_value;
} options[] = {{"start-time", 1}, {"stop-time", 1}, {"interval", 1}, {"tolerance", 1},
               {"solver", 1},     {"step", 1},      {"param", 1},    {"output", 1},
               {"quiet", 0},      {"list-vars", 0}, {"help", 0},   {"stats", 0},
               {"vars", 1}};
static const char *const kind_names[] = {"free", "computed", "structural", "constant"};

static int usage_error(const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    mdlc_report(MDLC_ERROR, "%s", msg);
    return 1;
}

static void print_help(const mdlc_model *m, const char *prog)
{
    printf("Usage: %s [options]\n"
           "Simulate %s and write the results as CSV.\n\n"
           "  --start-time T      start time (default %g)\n"
           "  --stop-time T       stop time (default %g)\n"
           "  --interval DT       output interval (default %g)\n"
           "  --tolerance TOL     relative and absolute tolerance (default %g)\n"
           "  --solver NAME       auto (default: bdf when the model is stiff over the\n"
           "                      whole run from the start, else dopri5, switching to bdf\n"
           "                      when it turns out stiff), bdf (implicit, stiff), dopri5\n"
           "                      (explicit adaptive) or rk4 (fixed step)\n"
           "  --step H            step of fixed-step solvers (default: the interval)\n"
           "  --param NAME=VALUE  set a free parameter (repeatable, see --list-vars)\n"
           "  --output FILE.csv   result file (default %s_res.csv, - for stdout)\n"
           "  --vars LIST         write only these variables (after time): names or\n"
           "                      patterns, comma-separated, * for any characters\n"
           "                      (e.g. 'C[*].v,der(*)'); default: all\n"
           "  --quiet             no progress line\n"
           "  --stats             print the solver's counters to stderr at the end\n"
           "  --list-vars         list variables and parameters, then exit\n"
           "  --help              show this help, then exit\n\n"
           "Options also take the form --name=value. Exit status: 0 success (also\n"
           "when the model calls terminate()), 1 bad command line or parameter, 2 the\n"
           "simulation failed (also a failed assert or an event storm); the CSV keeps\n"
           "the rows written before. At an event the CSV has two rows at its time:\n"
           "the values just before it, then those after it.\n",
           prog, m->name, m->start_time, m->stop_time, m->interval, m->tolerance, m->name);
}

/* A whole finite number (or true/false when booleans are allowed). */
static int parse_number(const char *s, double *out, int allow_bool)
{
    char *end;
    if (allow_bool && (strcmp(s, "true") == 0 || strcmp(s, "false") == 0)) {
        *out = s[0] == 't';
        return 1;
    }
    *out = strtod(s, &end);
    return *s && !isspace((unsigned char)*s) && *end == '\0' && isfinite(*out);
}

/* Levenshtein distance, letters compared ignoring case. */
static size_t edit_distance(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b), *row = malloc((lb + 1) * sizeof *row);
    if (!row)
        return (size_t)-1;
    for (size_t j = 0; j <= lb; j++)
        row[j] = j;
    for (size_t i = 1; i <= la; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= lb; j++) {
            size_t up = row[j];
            int same = tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 1]);
            size_t best = diag + !same;
            if (up + 1 < best)
                best = up + 1;
            if (row[j - 1] + 1 < best)
                best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    size_t d = row[lb];
    free(row);
    return d;
}

static int unknown_param(const mdlc_model *m, const char *name)
{
    size_t len = strlen(name), limit = len < 4 ? 1 : len < 9 ? 2 : 3, best_d = limit + 1;
    const char *best = NULL;
    for (int i = 0; i < m->n_params; i++) {
        size_t d = edit_distance(name, m->params[i].name);
        if (d < best_d) {
            best_d = d;
            best = m->params[i].name;
        }
    }
    for (int i = 0; i < m->n_vars; i++)
        if (strcmp(name, m->vars[i].name) == 0)
            return usage_error("'%s' cannot be set: it is a variable, not a parameter (computed by"
                               " the model's equations, or by the initialization for a"
                               " parameter with fixed = false)", name);
    if (best)
        return usage_error("unknown parameter '%s'; did you mean '%s'?", name, best);
    return usage_error("unknown parameter '%s' (see --list-vars)", name);
}

/* Apply NAME=VALUE to p; returns 0, or 1 after reporting an error. */
static int set_param(const mdlc_model *m, double *p, const char *arg)
{
    const char *eq = strchr(arg, '=');
    if (!eq || eq == arg)
        return usage_error("--param needs NAME=VALUE (got '%s')", arg);
    size_t len = (size_t)(eq - arg);
    int k = -1;
    for (int i = 0; i < m->n_params && k < 0; i++)
        if (strlen(m->params[i].name) == len && strncmp(m->params[i].name, arg, len) == 0)
            k = i;
    if (k < 0) {
        char *name = malloc(len + 1);
        if (!name)
            return usage_error("out of memory");
        memcpy(name, arg, len);
        name[len] = '\0';
        int rc = unknown_param(m, name);
        free(name);
        return rc;
    }
    const mdlc_param_info *pi = &m->params[k];
    switch (pi->kind) {
    case MDLC_PARAM_FREE:
        break;
    case MDLC_PARAM_COMPUTED:
        return usage_error("parameter '%s' cannot be set: it is computed from other parameters"
                           " (%s = %s); set those instead",
                           pi->name, pi->name, pi->binding);
    case MDLC_PARAM_STRUCTURAL:
        return usage_error("parameter '%s' is structural: it was fixed when the model was compiled"
                           " (change it with a modifier and rebuild)",
                           pi->name);
    default:
        return usage_error("'%s' is a constant and cannot be set", pi->name);
    }
    if (!parse_number(eq + 1, &p[k], 1))
        return usage_error("invalid value '%s' for parameter '%s' (expected a number)", eq + 1,
                           pi->name);
    return 0;
}

static void list_vars(const mdlc_model *m, const double *p)
{
    for (int i = 0; i < m->n_vars; i++)
        printf("variable\t%s\t%s\t%s\n", m->vars[i].name, m->vars[i].unit,
               m->vars[i].description);
    for (int i = 0; i < m->n_params; i++) {
        const mdlc_param_info *pi = &m->params[i];
        int kind = pi->kind >= 0 && pi->kind <= 3 ? pi->kind : 3;
        printf("parameter\t%s\t%.15g\t%s\t%s\t%s\n", pi->name, p[i], kind_names[kind], pi->unit,
               pi->description);
    }
}

/* name matches pattern, where * stands for any (possibly empty) run of characters */
static int glob_match(const char *pattern, size_t plen, const char *name)
{
    const char *star = NULL, *resume = NULL;
    size_t k = 0;
    while (*name) {
        if (k < plen && pattern[k] == '*') {
            star = pattern + ++k;
            resume = name;
        } else if (k < plen && pattern[k] == *name) {
            k++;
            name++;
        } else if (star) {
            k = (size_t)(star - pattern);
            name = ++resume;
        } else {
            return 0;
        }
    }
    while (k < plen && pattern[k] == '*')
        k++;
    return k == plen;
}

/* The v indices of the variables --vars names (list: comma-separated names or
 * patterns), ascending, into *columns; their number, or -1 after an error
 * (a pattern that matches nothing, an empty name). "time", the first column
 * anyway, may be named too. */
static int select_columns(const mdlc_model *m, const char *list, int **columns)
{
    int n = 0;
    char *chosen = calloc((size_t)m->n_vars + 1, 1);
    *columns = malloc(sizeof(int) * ((size_t)m->n_vars + 1));
    if (!chosen || !*columns) {
        free(chosen);
        usage_error("out of memory");
        return -1;
    }
    for (const char *p = list; ; p++) {
        size_t len = strcspn(p, ",");
        int matched = 0;
        for (int i = 0; i < m->n_vars && len > 0; i++)
            if (glob_match(p, len, m->vars[i].name)) {
                matched = 1;
                chosen[i] = 1;
            }
        if (!matched && !(len == 4 && strncmp(p, "time", 4) == 0)) { /* time: always there */
            free(chosen);
            if (len == 0)
                usage_error("--vars: an empty name in '%s'", list);
            else
                usage_error("--vars: no variable matches '%.*s' (see --list-vars)", (int)len, p);
            return -1;
        }
        p += len;
        if (*p == '\0')
            break;
    }
    for (int i = 0; i < m->n_vars; i++)
        if (chosen[i])
            (*columns)[n++] = i;
    free(chosen);
    return n;
}

static void print_stats(const mdlc_solver_stats *st)
{
    fprintf(stderr, "statistics:\n");
    if (isnan(st->switch_time))
        fprintf(stderr, "  solver                %s\n", st->method);
    else if (st->switch_at_start)
        fprintf(stderr, "  solver                auto: bdf from the start (stiff at t=%.6g)\n",
                st->switch_time);
    else
        fprintf(stderr, "  solver                auto: dopri5, bdf from t=%.6g (stiff)\n",
                st->switch_time);
    fprintf(stderr, "  steps                 %ld\n", st->steps);
    fprintf(stderr, "  rejected steps        %ld\n", st->rejected);
    fprintf(stderr, "  function evaluations  %ld\n", st->fevals);
    fprintf(stderr, "  Jacobian evaluations  %ld\n", st->jevals);
    fprintf(stderr, "  Newton iterations     %ld\n", st->newton);
    fprintf(stderr, "  Newton failures       %ld\n", st->newton_fails);
    fprintf(stderr, "  LU factorizations     %ld\n", st->lu);
    fprintf(stderr, "  state events          %ld\n", st->state_events);
    fprintf(stderr, "  time events           %ld\n", st->time_events);
    fprintf(stderr, "  step events           %ld\n", st->step_events);
    fprintf(stderr, "  CPU time              %.6f s (initialization and integration, output excluded)\n",
            st->cpu_time);
}

/* the result file being written, for the signal handler */
static const mdlc_csv *volatile current_csv;

static size_t append(char *buf, size_t at, size_t size, const char *s)
{
    while (*s && at + 1 < size)
        buf[at++] = *s++;
    return at;
}

/* Async-signal-safe: only write(2), no stdio. The writer blocks these signals
 * while it writes, so the row count and the file agree here. */
static void stop_on_signal(int sig)
{
    char msg[600], digits[24];
    size_t n = append(msg, 0, sizeof msg, "sim: error: stopped by ");
    n = append(msg, n, sizeof msg,
               sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP");
    const mdlc_csv *c = current_csv;
    if (c && c->fd >= 0 && c->fd != STDOUT_FILENO) {
        long rows = c->rows;
        int k = (int)sizeof digits - 1;
        digits[k] = '\0';
        do
            digits[--k] = (char)('0' + rows % 10);
        while ((rows /= 10) > 0 && k > 0);
        n = append(msg, n, sizeof msg, "; '");
        n = append(msg, n, sizeof msg, c->path);
        n = append(msg, n, sizeof msg, "' holds the header and ");
        n = append(msg, n, sizeof msg, digits + k);
        n = append(msg, n, sizeof msg, c->rows == 1 ? " whole row" : " whole rows");
    }
    n = append(msg, n, sizeof msg, "\n");
    if (write(STDERR_FILENO, msg, n) < 0) {
        /* nothing to do: the process ends anyway */
    }
    signal(sig, SIG_DFL);
    raise(sig);
}

static void install_signal_handlers(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = stop_on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    int sigs[] = {SIGINT, SIGTERM, SIGHUP};
    for (int i = 0; i < 3; i++) {
        struct sigaction old;
        /* a signal the parent ignores (nohup, a background job's SIGINT) stays ignored */
        if (sigaction(sigs[i], NULL, &old) == 0 && old.sa_handler != SIG_IGN)
            sigaction(sigs[i], &sa, NULL);
    }
    signal(SIGXFSZ, SIG_IGN);
}

static int run(const mdlc_model *m, int argc, char **argv, double *p)
{
    mdlc_sim_options o;
    const char *output = NULL, *vars = NULL;
    int list = 0, want_stats = 0;
    mdlc_solver_stats stats;
    mdlc_sim_default_options(m, &o);
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i], *value = NULL;
        if (strcmp(arg, "-h") == 0)
            arg = "--help";
        if (strncmp(arg, "--", 2) != 0)
            return usage_error("unexpected argument '%s' (see --help)", arg);
        size_t len = strcspn(arg + 2, "=");
        int opt = -1;
        for (int j = 0; j < (int)(sizeof options / sizeof options[0]) && opt < 0; j++)
            if (strlen(options[j].name) == len && strncmp(options[j].name, arg + 2, len) == 0)
                opt = j;
        if (opt < 0)
            return usage_error("unknown option '%.*s' (see --help)", (int)len + 2, arg);
        if (arg[2 + len] == '=') {
            if (!options[opt].has_value)
                return usage_error("option '--%s' takes no value", options[opt].name);
            value = arg + 3 + len;
        } else if (options[opt].has_value) {
            if (i + 1 >= argc)
                return usage_error("option '--%s' needs a value", options[opt].name);
            value = argv[++i];
        }
        double d = 0.0;
        if (opt <= O_TOL || opt == O_STEP)
            if (!parse_number(value, &d, 0))
                return usage_error("invalid value '%s' for --%s (expected a number)", value,
                                   options[opt].name);
        switch (opt) {
        case O_START: o.start_time = d; break;
        case O_STOP: o.stop_time = d; break;
        case O_INTERVAL: o.interval = d; break;
        case O_TOL: o.tolerance = d; break;
        case O_STEP:
            if (!(d > 0))
                return usage_error("the step must be positive (got %g)", d);
            o.step = d;
            break;
        case O_OUTPUT: output = value; break;
        case O_VARS: vars = value; break;
        case O_QUIET: o.quiet = 1; break;
        case O_STATS: want_stats = 1; break;
        case O_LIST: list = 1; break;
        case O_HELP: print_help(m, argc > 0 ? argv[0] : "sim"); return 0;
        case O_SOLVER:
            if (!(o.solver = mdlc_solver_find(value)))
                return usage_error("unknown solver '%s' (available: %s)", value,
                                   mdlc_solver_names());
            break;
        case O_PARAM:
            if (set_param(m, p, value))
                return 1;
            break;
        }
    }
    if (mdlc_sim_check_options(&o) != MDLC_OK)
        return 1; /* reported */
    if (list) {
        if (m->bind_parameters(p) >= MDLC_DISCARD)
            return usage_error("computing the bound parameters failed");
        list_vars(m, p);
        return 0;
    }

    int *columns = NULL, n_columns = -1;
    if (vars && (n_columns = select_columns(m, vars, &columns)) < 0) {
        free(columns);
        return 1;
    }
    char *def = NULL;
    if (!output) {
        def = malloc(strlen(m->name) + sizeof "_res.csv");
        if (!def) {
            free(columns);
            return usage_error("out of memory");
        }
        sprintf(def, "%s_res.csv", m->name);
        output = def;
    }
    mdlc_csv csv;
    int rc = 1;
    if (want_stats)
        o.stats = &stats;
    install_signal_handlers();
    current_csv = &csv;
    if (mdlc_csv_open_columns(&csv, output, m, columns, n_columns) == MDLC_OK) {
        rc = mdlc_sim_run(m, &o, p, &csv) == MDLC_OK ? 0 : 2;
        if (mdlc_csv_close(&csv) != MDLC_OK)
            rc = 2;
        if (want_stats)
            print_stats(&stats);
    } else if (csv.header_done) {
        rc = 2; /* the header's write failed: the output, not the command line */
    }
    free(def);
    free(columns);
    return rc;
}

int main(int argc, char **argv)
{
    const mdlc_model *m = &mdlc_generated_model;
    double *p = malloc(((size_t)m->n_params + 1) * sizeof *p);
    if (!p) {
        mdlc_report(MDLC_ERROR, "out of memory");
        return 1;
    }
    for (int i = 0; i < m->n_params; i++)
        p[i] = m->params[i].default_value;
    int rc = run(m, argc, argv, p);
    free(p);
    return rc;
}

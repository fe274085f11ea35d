/*
 * mdlc_csv.h - result file writer in the format of the MSL reference
 * results: a header of double-quoted names ("time", then every model
 * variable), then one row per output time, numbers as %.15g. Every row is
 * flushed, so a run that fails keeps all rows written before the failure.
 *
 * Return codes: MDLC_OK, or MDLC_ERROR (reported) when the file cannot be
 * opened or written.
 */
#ifndef MDLC_CSV_H
#define MDLC_CSV_H

#include <stdio.h>

#include "mdlc_model.h"

typedef struct {
    FILE *f;
    const char *path; /* as given; "-" is stdout */
    int n_cols;       /* values per row after time */
    long rows;        /* data rows written */
    double last_time; /* time of the last row */
    char *buf;        /* one row's text */
    const int *same_as; /* the model's csv_same_as, or NULL */
    int *cell;        /* start of each value's text in buf (n_cols + 1: the end) */
} mdlc_csv;

/* Create path ("-": stdout) and write the header for model's variables. */
int mdlc_csv_open(mdlc_csv *c, const char *path, const mdlc_model *model);
/* Write the row: t, v[0..n_cols-1]. */
int mdlc_csv_write_row(mdlc_csv *c, double t, const double *v);
/* Close the file (stdout is only flushed). */
int mdlc_csv_close(mdlc_csv *c);
/* Write x as printf's "%.15g" would, into buf (at least 24 bytes, NUL
 * terminated); returns the length. */
int mdlc_format_g15(char *buf, double x);

#endif

/*
 * mdlc_csv.h - result file writer in the format of the MSL reference
 * results: a header of double-quoted names ("time", then every model
 * variable, or the chosen ones: mdlc_csv_open_columns), then one row per
 * output time, numbers as %.15g. Every row goes to the file at once and
 * whole (never a part of one, whatever stops the run: a failed write is
 * undone, signals wait until the row is written), so a run that fails keeps
 * all rows written before the failure.
 *
 * Return codes: MDLC_OK, or MDLC_ERROR (reported, saying what the file
 * holds) when the file cannot be opened or written; after a failed write
 * every further row is refused.
 */
#ifndef MDLC_CSV_H
#define MDLC_CSV_H

#include <stdio.h>

#include "mdlc_model.h"

typedef struct {
    int fd;           /* the file's descriptor (stdout's for "-"); -1 when closed */
    int regular;      /* a regular file: a partial write can be cut off again */
    int header_done;  /* the header was attempted (messages then count rows) */
    int failed;       /* a write failed: no further rows */
    long long bytes;  /* bytes of the header and whole rows in the file */
    const char *path; /* as given; "-" is stdout */
    int n_cols;       /* values per row after time */
    int *columns;     /* the v index of each written value; NULL: all, in order */
    int *position;    /* with columns: the row position of each v index, -1 when left out */
    long rows;        /* data rows written */
    double last_time; /* time of the last row */
    char *buf;        /* one row's text */
    const int *same_as; /* the model's csv_same_as, or NULL */
    int *cell;        /* start of each value's text in buf (n_cols + 1: the end) */
} mdlc_csv;

/* Create path ("-": stdout) and write the header for model's variables. */
int mdlc_csv_open(mdlc_csv *c, const char *path, const mdlc_model *model);
/* The same for the n_columns variables columns[] (v indices, ascending) only:
 * the CSV writes those columns, in that order. */
int mdlc_csv_open_columns(mdlc_csv *c, const char *path, const mdlc_model *model,
                          const int *columns, int n_columns);
/* Write the row: t, then v[0..n_vars-1] (or the chosen columns of v). */
int mdlc_csv_write_row(mdlc_csv *c, double t, const double *v);
/* Close the file (stdout stays open). */
int mdlc_csv_close(mdlc_csv *c);
/* Write x as printf's "%.15g" would, into buf (at least 24 bytes, NUL
 * terminated); returns the length. */
int mdlc_format_g15(char *buf, double x);

#endif

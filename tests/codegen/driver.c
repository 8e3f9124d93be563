/* A user's program around a generated observer (tsobs export-c): reads a log (CSV with a header;
 * tests/cli/export_c.sh writes it with tsobs simulate --sample-time), runs NAME_init/NAME_step over
 * its rows and prints, per row, t and the estimate x^_k before that row's u and y are used (the
 * rows of `tsobs estimate --csv`, at the same round-trip precision).
 *
 *   driver LOG.csv U_COLUMNS Y_COLUMNS [XHAT0...]
 *
 * U_COLUMNS, Y_COLUMNS: comma-separated column names (u_u / y_x4,y_x1), "-" for none. Compiled with
 * -DOBS=<NAME> -DOBS_HEADER="<NAME>.h" (and -DOBS_REAL=float for a --float export) as C99 and as
 * C++. */
#include OBS_HEADER

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PASTE2(a, b) a##_##b
#define PASTE(a, b) PASTE2(a, b)
#define NX PASTE(OBS, NX)
#define NU PASTE(OBS, NU)
#define NY PASTE(OBS, NY)
#define STATE PASTE(OBS, state)
#define INIT PASTE(OBS, init)
#define STEP PASTE(OBS, step)

#ifndef OBS_REAL
#define OBS_REAL double
#endif

#define MAX_COLUMNS 512
#define MAX_LINE 65536

/* Splits `line` at commas in place; returns the field count. */
static int split(char *line, char **fields) {
  int n = 0;
  char *p = line;
  for (;;) {
    if (n == MAX_COLUMNS) return -1;
    fields[n++] = p;
    p = strchr(p, ',');
    if (!p) break;
    *p++ = '\0';
  }
  return n;
}

static void chomp(char *s) {
  size_t k = strlen(s);
  while (k > 0 && (s[k - 1] == '\n' || s[k - 1] == '\r')) s[--k] = '\0';
}

/* The column indices of the comma-separated `names` in the header; -1 on a missing one. */
static int find_columns(const char *names, char **header, int ncols, int *out, int want) {
  char buf[4096];
  char *fields[MAX_COLUMNS];
  int k, j, n;
  if (strcmp(names, "-") == 0) return want == 0 ? 0 : -1;
  if (strlen(names) >= sizeof buf) return -1;
  strcpy(buf, names);
  n = split(buf, fields);
  if (n != want) return -1;
  for (k = 0; k < n; ++k) {
    out[k] = -1;
    for (j = 0; j < ncols; ++j)
      if (strcmp(fields[k], header[j]) == 0) out[k] = j;
    if (out[k] < 0) {
      fprintf(stderr, "driver: no column '%s' in the log\n", fields[k]);
      return -1;
    }
  }
  return 0;
}

int main(int argc, char **argv) {
  static char line[MAX_LINE], head[MAX_LINE];
  char *header[MAX_COLUMNS], *fields[MAX_COLUMNS];
  int ucol[NU + 1], ycol[NY + 1], ncols, tcol = -1, j, a;
  OBS_REAL xhat0[NX], u[NU + 1], y[NY + 1];
  STATE s;
  FILE *f;
  if (argc != 4 && argc != 4 + NX) {
    fprintf(stderr, "usage: %s LOG.csv U_COLUMNS Y_COLUMNS [XHAT0 x %d]\n", argv[0], NX);
    return 2;
  }
  f = fopen(argv[1], "r");
  if (!f || !fgets(head, sizeof head, f)) {
    fprintf(stderr, "driver: cannot read %s\n", argv[1]);
    return 2;
  }
  chomp(head);
  ncols = split(head, header);
  for (j = 0; j < ncols; ++j)
    if (strcmp(header[j], "t") == 0) tcol = j;
  if (tcol < 0 || find_columns(argv[2], header, ncols, ucol, NU) != 0 || find_columns(argv[3], header, ncols, ycol, NY) != 0) {
    fprintf(stderr, "driver: the log lacks t or the u/y columns given\n");
    return 2;
  }
  for (a = 0; a < NX; ++a) xhat0[a] = (OBS_REAL)(argc == 4 ? 0.0 : strtod(argv[4 + a], NULL));
  INIT(&s, xhat0);
  while (fgets(line, sizeof line, f)) {
    chomp(line);
    if (line[0] == '\0') continue;
    if (split(line, fields) != ncols) {
      fprintf(stderr, "driver: a row with the wrong field count\n");
      return 2;
    }
    printf("%.17g", strtod(fields[tcol], NULL));
    for (a = 0; a < NX; ++a) printf(",%.17g", (double)s.xhat[a]);
    printf("\n");
    for (j = 0; j < NU; ++j) u[j] = (OBS_REAL)strtod(fields[ucol[j]], NULL);
    for (j = 0; j < NY; ++j) y[j] = (OBS_REAL)strtod(fields[ycol[j]], NULL);
    STEP(&s, u, y);
  }
  fclose(f);
  return 0;
}

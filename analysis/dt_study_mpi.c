/* dtsim: a study on MPI ranks (see dt_study_mpi.h). */
#include "dt_study_mpi.h"

#include <stdlib.h>
#include <string.h>

#ifdef DT_HAVE_MPI
#include <mpi.h>
#include <pthread.h>
#include <time.h>

enum { TAG_WORK = 1, TAG_RESULT = 2 };

int dt_study_mpi_wanted(void) {
  return getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMI_SIZE") || getenv("PMIX_RANK");
}

int dt_study_mpi_init(int *rank) {
  int provided = 0;
  /* only the main thread of each rank calls MPI; rank 0's threads simulate */
  if (MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) return -1;
  MPI_Comm_rank(MPI_COMM_WORLD, rank);
  return 0;
}

int dt_study_mpi_agree(int rc) {
  int out = rc;
  MPI_Allreduce(&rc, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return out;
}

void dt_study_mpi_abort(int code) { MPI_Abort(MPI_COMM_WORLD, code); }

void dt_study_mpi_end(void) {
  int fin = 0;
  MPI_Finalized(&fin);
  if (!fin) MPI_Finalize();
}

/* A result message: sample index, wall time, then the line's bytes (index
 * -1: "ready", the first message of a rank). */
static int send_result(long i, double wall, const char *line) {
  size_t n = line ? strlen(line) : 0;
  char *buf = malloc(sizeof(long) + sizeof(double) + n);
  if (!buf) return -1;
  memcpy(buf, &i, sizeof i);
  memcpy(buf + sizeof i, &wall, sizeof wall);
  /* a byte message (index, wall time, the row's n bytes): no terminating NUL is sent */
  if (n) memcpy(buf + sizeof i + sizeof wall, line, n); // NOLINT(bugprone-not-null-terminated-result)
  int rc = MPI_Send(buf, (int)(sizeof i + sizeof wall + n), MPI_BYTE, 0, TAG_RESULT, MPI_COMM_WORLD);
  free(buf);
  return rc == MPI_SUCCESS ? 0 : -1;
}

static void worker_rank(const dtStudy *s) {
  long i = -1;
  double wall = 0;
  char *line = NULL;
  for (;;) {
    if (send_result(i, wall, line)) break;
    free(line);
    line = NULL;
    MPI_Recv(&i, 1, MPI_LONG, 0, TAG_WORK, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (i < 0) break;
    line = dt_study_sample(s, i, &wall);
    if (!line) i = -2; /* out of memory: rank 0 records the sample as failed to send */
  }
  free(line);
}

typedef struct {
  dtStudyExec *x;
  int nthreads;
} Local;

static void *local_threads(void *arg) {
  Local *l = arg;
  pthread_t th[64];
  int started = 0;
  for (int k = 1; k < l->nthreads; k++)
    if (pthread_create(&th[started], NULL, dt_study_exec_work, l->x) == 0) started++;
  dt_study_exec_work(l->x);
  for (int k = 0; k < started; k++) pthread_join(th[k], NULL);
  return NULL;
}

/* Rank 0: serve the other ranks on this (the main) thread while its own
 * threads run samples from the same queue. */
static int root_rank(const dtStudy *s, const char *path, const dtStudyRunOptions *o, dtStudyRows *rows,
                     int size, dtError *err) {
  dtStudyExec *x = dt_study_exec_new(s, path, o, rows, err);
  if (!x) {
    for (int r = 1; r < size; r++) { /* release the ranks */
      long stop = -1;
      MPI_Status st;
      int n;
      MPI_Probe(r, TAG_RESULT, MPI_COMM_WORLD, &st);
      MPI_Get_count(&st, MPI_BYTE, &n);
      char *b = malloc((size_t)n + 1);
      MPI_Recv(b, n, MPI_BYTE, r, TAG_RESULT, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      free(b);
      MPI_Send(&stop, 1, MPI_LONG, r, TAG_WORK, MPI_COMM_WORLD);
    }
    return err->code ? err->code : DT_ERR_IO;
  }
  Local l = {x, o->nthreads < 1 ? 1 : o->nthreads > 64 ? 64 : o->nthreads};
  pthread_t lt;
  int have_local = pthread_create(&lt, NULL, local_threads, &l) == 0;
  int active = size - 1;
  while (active > 0) {
    MPI_Status st;
    int n, have = 0;
    /* poll with a pause: a blocking MPI_Probe spins a core that rank 0's own
     * simulation threads need */
    for (;;) {
      MPI_Iprobe(MPI_ANY_SOURCE, TAG_RESULT, MPI_COMM_WORLD, &have, &st);
      if (have) break;
      nanosleep(&(struct timespec){0, 1000000}, NULL);
    }
    MPI_Get_count(&st, MPI_BYTE, &n);
    char *b = malloc((size_t)n + 1);
    MPI_Recv(b, n, MPI_BYTE, st.MPI_SOURCE, TAG_RESULT, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    long i = -1;
    double wall = 0;
    if (b && n >= (int)(sizeof i + sizeof wall)) {
      memcpy(&i, b, sizeof i);
      memcpy(&wall, b + sizeof i, sizeof wall);
      if (i >= 0) {
        size_t len = (size_t)n - sizeof i - sizeof wall;
        char *line = malloc(len + 1);
        if (line) {
          memcpy(line, b + sizeof i + sizeof wall, len);
          line[len] = '\0';
        }
        dt_study_exec_done(x, i, line, wall);
      }
    }
    free(b);
    long next = dt_study_exec_next(x);
    MPI_Send(&next, 1, MPI_LONG, st.MPI_SOURCE, TAG_WORK, MPI_COMM_WORLD);
    if (next < 0) active--;
  }
  if (have_local)
    pthread_join(lt, NULL);
  else
    local_threads(&l);
  return dt_study_exec_finish(x, err);
}

int dt_study_mpi_run(const dtStudy *s, const char *path, const dtStudyRunOptions *o, dtStudyRows *rows,
                     dtError *err) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  memset(rows, 0, sizeof *rows);
  if (rank != 0) {
    worker_rank(s);
    return 0;
  }
  return root_rank(s, path, o, rows, size, err);
}

#else /* no MPI: dtsim study runs on threads only */

int dt_study_mpi_wanted(void) { return 0; }
int dt_study_mpi_init(int *rank) {
  *rank = 0;
  return -1;
}
int dt_study_mpi_agree(int rc) { return rc; }
int dt_study_mpi_run(const dtStudy *s, const char *path, const dtStudyRunOptions *o, dtStudyRows *rows,
                     dtError *err) {
  return dt_study_run(s, path, o, rows, err);
}
void dt_study_mpi_abort(int code) { (void)code; }
void dt_study_mpi_end(void) {}

#endif

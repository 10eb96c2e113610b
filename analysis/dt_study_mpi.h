/* dtsim: a study on MPI ranks (mpirun -n N dtsim study ...).  Rank 0 opens
 * the results file (resuming as dt_study_run does), hands out sample indices
 * one at a time as ranks ask (dynamic: a slow sample does not hold the
 * others up), runs samples itself on its own threads meanwhile, and writes
 * every row it gathers; the other ranks compute samples and send their CSV
 * lines back, writing no file (no shared filesystem assumed; each rank reads
 * the model and study files itself).  A row is the same text whichever rank
 * made it, so the file equals the threaded run's.
 *
 * Built only into the dtsim program when CMake finds MPI (DT_HAVE_MPI; the
 * library libdtsim does not depend on MPI); without it the functions below
 * are stubs and dt_study_mpi_wanted() is 0. */
#ifndef DT_STUDY_MPI_H
#define DT_STUDY_MPI_H

#include "dt_study.h"

/* 1 when started by mpirun with MPI support built in (the launcher's
 * environment: OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK). */
int dt_study_mpi_wanted(void);
/* MPI_Init_thread (funneled); *rank.  0 or -1. */
int dt_study_mpi_init(int *rank);
/* The largest rc over the ranks (all stop together when one cannot load). */
int dt_study_mpi_agree(int rc);
/* Run s: rank 0 as described above (returns like dt_study_run; rows filled),
 * other ranks until rank 0 says stop (rows empty).  Collective. */
int dt_study_mpi_run(const dtStudy *s, const char *path, const dtStudyRunOptions *o, dtStudyRows *rows,
                     dtError *err);
void dt_study_mpi_abort(int code);
void dt_study_mpi_end(void);

#endif

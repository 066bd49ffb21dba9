/* The cost of nmd train's gradient reduction alone (docs/distributed.md): one
 * MPI_Allreduce (sum, in place) of FLOATS floats, after a barrier so no process
 * waits for another's compute; prints the median of REPS calls in ms.
 *   mpicc -O2 benchmarks/mpi_allreduce.c -o mpi_allreduce
 *   mpirun -np 2 ./mpi_allreduce [FLOATS] [REPS] */
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>

static int compare(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  const int n = argc > 1 ? atoi(argv[1]) : 293524, reps = argc > 2 ? atoi(argv[2]) : 200;
  float* buf = calloc((size_t)n, sizeof(float)); /* n floats */
  double* t = malloc((size_t)reps * sizeof(double));
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  for (int i = 0; i < reps; ++i) {
    MPI_Barrier(MPI_COMM_WORLD);
    const double start = MPI_Wtime();
    MPI_Allreduce(MPI_IN_PLACE, buf, n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
    t[i] = MPI_Wtime() - start;
  }
  qsort(t, (size_t)reps, sizeof(double), compare);
  if (rank == 0)
    printf("allreduce of %d floats (%d bytes) over %d processes: median %.3f ms\n", n,
           n * (int)sizeof(float), size, t[reps / 2] * 1e3);
  free(buf);
  free(t);
  MPI_Finalize();
  return 0;
}

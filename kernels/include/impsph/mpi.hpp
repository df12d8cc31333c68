#pragma once
// impsph::mpi (target impsph::mpi, built when MPI is found): the distributed-memory pieces for a
// host code that owns its arrays: rank-order reductions and exact selection (mpi/reduce.hpp), a
// recursive-coordinate-bisection partition (mpi/partition.hpp), ghost exchange (mpi/halo.hpp)
// and migration by destination rank (mpi/distributor.hpp).
#include "impsph/mpi/distributor.hpp"
#include "impsph/mpi/halo.hpp"
#include "impsph/mpi/partition.hpp"
#include "impsph/mpi/reduce.hpp"
#include "impsph/mpi/space.hpp"

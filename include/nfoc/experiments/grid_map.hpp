#pragma once
// A map over a two-dimensional grid of initial conditions (a basin of attraction, a controllability
// map): one independent evaluation per cell, on every core. Cells are stored first-axis-fastest,
// index = j * first.count + i for first value i and second value j, so the map does not depend on
// the number of threads. Any plant and controller: the caller's cell function runs the closed
// loop from the cell's two values and says what it found.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/experiments/grid_axis.hpp"
#include "nfoc/experiments/parallel.hpp"

namespace nfoc {

template <class Cell>
struct GridMap {
  std::vector<double> first_values, second_values;  ///< the axes' grid values, ascending
  std::vector<Cell> cells;                          ///< first-axis-fastest

  std::size_t Index(std::size_t i, std::size_t j) const { return j * first_values.size() + i; }
  double First(std::size_t cell) const { return first_values[cell % first_values.size()]; }
  double Second(std::size_t cell) const { return second_values[cell / first_values.size()]; }
};

/// The map's cells in index order, or only those listed in @p only (the rest stay Cell{}): the
/// cells of one share of a map split across processes. @p cell(first, second, worker) is called
/// once per cell, concurrently with distinct workers in [0, WorkerCount(parallel)): give each
/// worker its own controller (NFOC keeps a warm start between calls).
/// @throws InputError("first" / "second", ...) for an invalid axis, InputError("cells", ...) for
/// an index outside the grid; an exception from @p cell is rethrown after the workers stop.
template <class Cell>
GridMap<Cell> MapGrid(const GridAxis& first, const GridAxis& second,
                      const std::function<Cell(double first, double second, unsigned worker)>& cell,
                      const ParallelOptions& parallel = {},
                      const std::vector<std::size_t>& only = {}) {
  first.Validate("first");
  second.Validate("second");
  GridMap<Cell> map;
  map.first_values = first.Values();
  map.second_values = second.Values();
  const std::size_t total = map.first_values.size() * map.second_values.size();
  map.cells.assign(total, Cell{});
  std::vector<std::size_t> all;
  if (only.empty()) {
    all.resize(total);
    for (std::size_t k = 0; k < total; ++k) all[k] = k;
  }
  const std::vector<std::size_t>& todo = only.empty() ? all : only;
  for (std::size_t k : todo)
    if (k >= total) throw InputError("cells", fmt::format("cell {} is outside the grid", k));
  ParallelFor(
      todo.size(),
      [&](std::size_t k, unsigned worker) {
        const std::size_t c = todo[k];
        map.cells[c] = cell(map.First(c), map.Second(c), worker);
      },
      parallel);
  return map;
}

}  // namespace nfoc

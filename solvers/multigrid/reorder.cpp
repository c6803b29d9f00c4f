// Breadth-first renumbering of the multigrid's unknowns and the split of
// small components (detail_setup.h).
#include "solvers/multigrid/detail_setup.h"

namespace blend::solvers::mg_detail {

std::vector<int> breadth_first_order(const SpMat& lower, std::vector<int>* component_sizes) {
  const Index n = lower.rows();
  const std::vector<int> outer_v = full_column_starts(lower, KeptRange{{}, 0, n});
  std::vector<int> inner_v(static_cast<std::size_t>(outer_v.back()));
  {
    const int* lo = lower.outerIndexPtr();
    const int* li = lower.innerIndexPtr();
    std::vector<int> pos(outer_v.begin(), outer_v.end() - 1);
    // Column j: its mirrored entries (rows < j, met in increasing order)
    // before its own (rows >= j): sorted, as the full matrix's column.
    for (Index j = 0; j < n; ++j)
      for (int p = lo[j]; p < lo[j + 1]; ++p) {
        inner_v[static_cast<std::size_t>(pos[static_cast<std::size_t>(j)]++)] = li[p];
        if (li[p] != j)
          inner_v[static_cast<std::size_t>(pos[static_cast<std::size_t>(li[p])]++)] =
              static_cast<int>(j);
      }
  }
  const int* outer = outer_v.data();
  const int* inner = inner_v.data();
  std::vector<int> new_of_old(static_cast<std::size_t>(n), -1), queue;
  std::vector<int> seen(static_cast<std::size_t>(n), -1);
  queue.reserve(static_cast<std::size_t>(n));
  auto bfs = [&](int start, int stamp, bool assign) {
    std::size_t head = queue.size();
    const std::size_t first = head;
    queue.push_back(start);
    seen[static_cast<std::size_t>(start)] = stamp;
    while (head < queue.size()) {
      const int v = queue[head++];
      for (int p = outer[v]; p < outer[v + 1]; ++p) {
        const int w = inner[p];
        if (seen[static_cast<std::size_t>(w)] == stamp) continue;
        seen[static_cast<std::size_t>(w)] = stamp;
        queue.push_back(w);
      }
    }
    const int last = queue.back();
    if (!assign) queue.resize(first);
    return last;
  };
  int next = 0;
  for (Index s = 0; s < n; ++s) {
    if (new_of_old[static_cast<std::size_t>(s)] >= 0) continue;
    const std::size_t first = queue.size();
    const int far = bfs(static_cast<int>(s), 2 * static_cast<int>(s), false);
    bfs(far, 2 * static_cast<int>(s) + 1, true);
    for (std::size_t q = first; q < queue.size(); ++q)
      new_of_old[static_cast<std::size_t>(queue[q])] = next++;
    if (component_sizes) component_sizes->push_back(static_cast<int>(queue.size() - first));
  }
  return new_of_old;
}

Index move_small_components_last(std::vector<int>& new_of_old, const std::vector<int>& sizes,
                                 int limit) {
  const std::size_t m = sizes.size();
  std::vector<int> start(m), target(m);
  Index large = 0, small = 0;
  for (std::size_t c = 0, s = 0; c < m; s += static_cast<std::size_t>(sizes[c]), ++c) {
    start[c] = static_cast<int>(s);
    if (sizes[c] > limit) large += sizes[c];
  }
  Index next_large = 0, next_small = large;
  for (std::size_t c = 0; c < m; ++c) {
    if (sizes[c] > limit) {
      target[c] = static_cast<int>(next_large);
      next_large += sizes[c];
    } else {
      target[c] = static_cast<int>(next_small);
      next_small += sizes[c];
      small += sizes[c];
    }
  }
  if (small == 0) return 0;
  std::vector<int> component_of(new_of_old.size());
  for (std::size_t c = 0; c < m; ++c)
    std::fill_n(component_of.begin() + start[c], sizes[c], static_cast<int>(c));
  for (int& v : new_of_old) {
    const int c = component_of[static_cast<std::size_t>(v)];
    v = target[static_cast<std::size_t>(c)] + (v - start[static_cast<std::size_t>(c)]);
  }
  return small;
}

}  // namespace blend::solvers::mg_detail

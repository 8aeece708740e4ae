// Connected components for the assignment and fusion code: a union-find over a caller-owned
// parent vector (kept in a workspace so that a frame allocates nothing), and the grouping of
// items by component as a counting sort.
#pragma once

#include <numeric>
#include <vector>

namespace cdkf {

// Union-find over elements 0..n-1 with path halving. Holds a reference to `parent`, which it
// resets to n singletons; the caller keeps the vector alive (and may reuse it afterwards).
class DisjointSets {
 public:
  DisjointSets(std::vector<int>* parent, int n) : parent_(*parent) {
    parent_.resize(static_cast<size_t>(n));
    std::iota(parent_.begin(), parent_.end(), 0);
  }

  int Find(int a) {
    while (parent_[a] != a) a = parent_[a] = parent_[parent_[a]];
    return a;
  }
  // Joins the sets of a and b; the root of b's set becomes the root of both. Returns whether
  // they were apart.
  bool Union(int a, int b) {
    const int rb = Find(b);
    const int ra = Find(a);
    if (ra == rb) return false;
    parent_[ra] = rb;
    return true;
  }

 private:
  std::vector<int>& parent_;
};

// Groups items 0..n-1 by `root_of(i)` (an int in [0, num_roots)): groups are numbered in order
// of their first item and hold their items in increasing order. On return `group_of_item[i]` is
// item i's group, and group g's items are members[begin[g] .. begin[g + 1]). `group_of_root`
// and `next` are scratch. Returns the number of groups.
template <typename RootOf>
int GroupByRoot(int n, int num_roots, RootOf root_of, std::vector<int>* group_of_root,
                std::vector<int>* group_of_item, std::vector<int>* next, std::vector<int>* begin,
                std::vector<int>* members) {
  group_of_root->assign(static_cast<size_t>(num_roots), -1);
  group_of_item->resize(static_cast<size_t>(n));
  begin->assign(1, 0);
  for (int i = 0; i < n; ++i) {
    const int r = root_of(i);
    int& g = (*group_of_root)[static_cast<size_t>(r)];
    if (g < 0) {
      g = static_cast<int>(begin->size()) - 1;
      begin->push_back(0);
    }
    (*group_of_item)[static_cast<size_t>(i)] = g;
    ++(*begin)[static_cast<size_t>(g) + 1];
  }
  const int num_groups = static_cast<int>(begin->size()) - 1;
  for (int g = 0; g < num_groups; ++g) (*begin)[g + 1] += (*begin)[g];
  next->assign(begin->begin(), begin->end() - 1);
  members->resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    (*members)[static_cast<size_t>((*next)[(*group_of_item)[static_cast<size_t>(i)]]++)] = i;
  }
  return num_groups;
}

}  // namespace cdkf

// Baseline for the A* benchmark: a plain binary-heap A* (std::priority_queue with lazy
// deletion), 8-connected, octile step lengths and heuristic, no corner cutting.
//
// Input (stdin, text): "W H" then H lines of W characters ('.' free, '#' blocked, row 0 = top),
// then "N" and N lines "sc sr gc gr". Output: one line per query "cost expansions microseconds";
// cost is -1 when the goal is unreachable. Each query resets its arrays (O(W*H)), as a plain
// implementation does.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <queue>
#include <string>
#include <utility>
#include <vector>

int main() {
  std::ios::sync_with_stdio(false);
  int w, h;
  if (!(std::cin >> w >> h) || w <= 0 || h <= 0) { std::cerr << "bad header\n"; return 2; }
  std::vector<unsigned char> free_(static_cast<size_t>(w) * h);
  for (int r = 0; r < h; ++r) {
    std::string line;
    std::cin >> line;
    if (static_cast<int>(line.size()) != w) { std::cerr << "bad row " << r << "\n"; return 2; }
    for (int c = 0; c < w; ++c) free_[static_cast<size_t>(r) * w + c] = line[c] == '.';
  }
  int n;
  std::cin >> n;
  const double SQ2 = std::sqrt(2.0);
  const int dc[8] = {1, 0, -1, 0, 1, -1, -1, 1};
  const int dr[8] = {0, 1, 0, -1, 1, 1, -1, -1};
  std::vector<double> g(free_.size());
  std::vector<unsigned char> closed(free_.size());
  auto is_free = [&](int c, int r) { return c >= 0 && r >= 0 && c < w && r < h && free_[static_cast<size_t>(r) * w + c]; };
  for (int q = 0; q < n; ++q) {
    int sc, sr, gc, gr;
    std::cin >> sc >> sr >> gc >> gr;
    auto t0 = std::chrono::steady_clock::now();
    std::fill(g.begin(), g.end(), INFINITY);
    std::fill(closed.begin(), closed.end(), 0);
    auto heur = [&](int c, int r) {
      double dx = std::abs(c - gc), dy = std::abs(r - gr);
      double lo = dx < dy ? dx : dy, hi = dx < dy ? dy : dx;
      return (hi - lo) + SQ2 * lo;
    };
    typedef std::pair<double, int> Item;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
    int s = sr * w + sc, goal = gr * w + gc;
    g[s] = 0;
    open.push(Item(heur(sc, sr), s));
    long expansions = 0;
    double cost = -1;
    while (!open.empty()) {
      int u = open.top().second;
      open.pop();
      if (closed[u]) continue;
      closed[u] = 1;
      ++expansions;
      if (u == goal) { cost = g[u]; break; }
      int uc = u % w, ur = u / w;
      for (int k = 0; k < 8; ++k) {
        int vc = uc + dc[k], vr = ur + dr[k];
        if (!is_free(vc, vr)) continue;
        if (k >= 4 && (!is_free(uc + dc[k], ur) || !is_free(uc, ur + dr[k]))) continue;
        int v = vr * w + vc;
        if (closed[v]) continue;
        double nv = g[u] + (k < 4 ? 1.0 : SQ2);
        if (nv < g[v]) {
          g[v] = nv;
          open.push(Item(nv + heur(vc, vr), v));
        }
      }
    }
    auto us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%.9f %ld %.3f\n", cost, expansions, us);
  }
  return 0;
}

/* pfsph core unit tests -- the runner: pfsph_core_tests [--list] [name ...] */
#include "check.h"

#include <cstdio>
#include <cstring>
#include <set>

int main(int argc, char **argv)
{
  std::set<std::string> wanted;
  for (int i = 1; i < argc; i++) {
    if (std::strcmp(argv[i], "--list") == 0) {
      for (auto &t : check::registry()) std::printf("%s\n", t.name.c_str());
      return 0;
    }
    wanted.insert(argv[i]);
  }
  int run = 0, failed = 0;
  for (auto &t : check::registry()) {
    if (!wanted.empty() && !wanted.count(t.name)) continue;
    const size_t before = check::failures().size();
    try {
      t.body();
    } catch (std::exception &e) {
      check::fail(t.name.c_str(), 0, std::string("unexpected exception: ") + e.what());
    }
    run++;
    const bool ok = check::failures().size() == before;
    if (!ok) failed++;
    std::printf("%-50s %s\n", t.name.c_str(), ok ? "ok" : "FAILED");
    for (size_t k = before; k < check::failures().size(); k++) std::printf("    %s\n", check::failures()[k].c_str());
  }
  if (run == 0) {
    std::printf("no test matched\n");
    return 2;
  }
  std::printf("%d test(s), %d failed\n", run, failed);
  return failed ? 1 : 0;
}

/* pfsph core unit tests -- a minimal test registry (no dependency beyond the C++ standard
 * library): TEST(name) { ... } defines a test; CHECK(cond), CHECK_NEAR(a, b, tol) and
 * CHECK_THROWS(expr, "substring") record failures with the file and line; main() runs every
 * test, or those named on the command line, and --list prints the names. */
#ifndef PFSPH_TESTS_CHECK_H
#define PFSPH_TESTS_CHECK_H

#include <cmath>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace check {

struct Test {
  std::string name;
  std::function<void()> body;
};

inline std::vector<Test> &registry()
{
  static std::vector<Test> tests;
  return tests;
}

inline std::vector<std::string> &failures()
{
  static std::vector<std::string> f;
  return f;
}

struct Register {
  Register(const char *name, std::function<void()> body) { registry().push_back({name, std::move(body)}); }
};

inline void fail(const char *file, int line, const std::string &what)
{
  std::ostringstream s;
  s << file << ":" << line << ": " << what;
  failures().push_back(s.str());
}

inline std::string show(double x)
{
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

}    // namespace check

#define PFSPH_CAT2(a, b) a##b
#define PFSPH_CAT(a, b) PFSPH_CAT2(a, b)
#define TEST(name)                                                              \
  static void PFSPH_CAT(test_, name)();                                         \
  static check::Register PFSPH_CAT(reg_, name)(#name, &PFSPH_CAT(test_, name)); \
  static void PFSPH_CAT(test_, name)()

#define CHECK(cond)                                                          \
  do {                                                                       \
    if (!(cond)) check::fail(__FILE__, __LINE__, "CHECK(" #cond ") failed"); \
  } while (0)

#define CHECK_MSG(cond, msg)                     \
  do {                                           \
    if (!(cond)) {                               \
      std::ostringstream s_;                     \
      s_ << "CHECK(" #cond ") failed: " << msg;  \
      check::fail(__FILE__, __LINE__, s_.str()); \
    }                                            \
  } while (0)

#define CHECK_NEAR(a, b, tol)                                                                                       \
  do {                                                                                                              \
    const double a_ = (a), b_ = (b), t_ = (tol);                                                                    \
    if (!(std::fabs(a_ - b_) <= t_))                                                                                \
      check::fail(__FILE__, __LINE__,                                                                               \
                  std::string("CHECK_NEAR(" #a ", " #b ") failed: ") + check::show(a_) + " vs " + check::show(b_) + \
                      ", |diff| " + check::show(std::fabs(a_ - b_)) + " > " + check::show(t_));                     \
  } while (0)

#define CHECK_THROWS(expr, substring)                                                                         \
  do {                                                                                                        \
    bool thrown_ = false;                                                                                     \
    try {                                                                                                     \
      expr;                                                                                                   \
    } catch (std::exception & e_) {                                                                           \
      thrown_ = true;                                                                                         \
      if (std::string(e_.what()).find(substring) == std::string::npos)                                        \
        check::fail(__FILE__, __LINE__,                                                                       \
                    std::string("exception of " #expr " does not name '") + (substring) + "': " + e_.what()); \
    }                                                                                                         \
    if (!thrown_) check::fail(__FILE__, __LINE__, "no exception from " #expr);                                \
  } while (0)

#endif

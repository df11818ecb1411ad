/* pfsph -- plugin registration only.  LAMMPS calls lammpsplugin_init() when it loads
 * pfsphplugin.so (through LAMMPS_PLUGIN_PATH, which the lammps.plugins entry point of the
 * Python package fills in).
 *
 * pfsphplugin.so is built for the baseline x86-64 (SSE2).  Beside it, pfsph-x86-64-v3.so and
 * pfsph-x86-64-v4.so are the same plugin built for x86-64-v3 (AVX2, FMA) and x86-64-v4 (AVX-512);
 * the baseline hands the registration over to the highest copy the CPU runs, so that LAMMPS
 * creates the styles of the faster copy (docs/install.md, "Vector code").  PFSPH_ISA=baseline
 * keeps the baseline, PFSPH_ISA=x86-64-v3 stops at x86-64-v3. */
#include "lammpsplugin_abi.h"

#include "command_pfsph_set.h"
#include "compute_pfsph_atom.h"
#include "compute_pfsph_global.h"
#include "fix_pfsph_contact.h"
#include "fix_pfsph_integrate.h"
#include "fix_pfsph_state.h"
#include "fix_pfsph_symmetry.h"
#include "fix_pfsph_traction.h"
#include "fix_pfsph_velocity.h"
#include "pair_pfsph.h"

#include "exact_sum.h"

#include "comm.h"
#include "force.h"
#include "lammps.h"
#include "utils.h"

#include <dlfcn.h>
#include <strings.h>

#include <cstdlib>
#include <cstring>
#include <string>

using namespace LAMMPS_NS;

#ifdef PFSPH_ISA_VARIANT
const char *pfsph_isa_name = PFSPH_ISA_VARIANT;
#else
const char *pfsph_isa_name = "baseline x86-64";
#endif

namespace {
// the version string of the LAMMPS build this plugin is compiled for (lammps==2025.7.22.4.0)
constexpr const char *kLammpsVersion = "22 Jul 2025";
constexpr const char *kAuthor = "pfsph developers";

void *pair_pfsph_creator(LAMMPS *lmp)
{
  return new PairPfsph(lmp);
}
// pfsph/omp (picked by -sf omp): the same style with its particle loops on OpenMP threads
void *pair_pfsph_omp_creator(LAMMPS *lmp)
{
  return new PairPfsph(lmp, true);
}
template <class T> void *fix_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new T(lmp, argc, argv);
}
template <class T> void *compute_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new T(lmp, argc, argv);
}

void *command_pfsph_set_creator(LAMMPS *lmp)
{
  return new PfsphSet(lmp);
}

void add(lammpsplugin_regfunc reg, void *lmp, void *handle, const char *style, const char *name, const char *info,
         lammpsplugin_factory1 *v1, lammpsplugin_factory2 *v2)
{
  lammpsplugin_t p;
  p.version = kLammpsVersion;
  p.style = style;
  p.name = name;
  p.info = info;
  p.author = kAuthor;
  if (v1) p.creator.v1 = v1;
  else p.creator.v2 = v2;
  p.handle = handle;
  reg(&p, lmp);
}
}    // namespace

#ifdef PFSPH_HAVE_ISA_VARIANTS
namespace {
// load pfsph-<level>.so from beside this file and let it register its styles; false (with a
// WARNING) if it is missing or cannot be loaded
bool register_variant(void *lmp, void *regfunc, const char *level, bool root)
{
  Dl_info info;
  if (!dladdr((void *) &register_variant, &info) || !info.dli_fname) return false;
  std::string path = info.dli_fname;
  path = path.substr(0, path.find_last_of('/') + 1) + "pfsph-" + level + ".so";
  void *variant = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!variant) {
    const char *why = dlerror();
    if (root) utils::logmesg((LAMMPS *) lmp, "pfsph: WARNING: could not load {} ({})\n", path, why);
    return false;
  }
  auto init = (void (*)(void *, void *, void *)) dlsym(variant, "lammpsplugin_init");
  if (!init) {
    dlclose(variant);
    return false;
  }
  init(lmp, variant, regfunc);
  return true;
}
}    // namespace

// the highest copy beside this file that the CPU runs (and PFSPH_ISA allows) takes over the
// registration; false: register this build's styles (PFSPH_ISA=baseline, an older CPU, or no
// copy could be loaded)
bool hand_over_to_variant(void *lmp, void *regfunc)
{
  const char *want = std::getenv("PFSPH_ISA");
  auto *l = (LAMMPS *) lmp;
  const bool root = l->comm->me == 0;
  // the levels built beside this file that PFSPH_ISA allows
#ifdef PFSPH_HAVE_ISA_V3
  bool v3 = true;
#else
  bool v3 = false;
#endif
#ifdef PFSPH_HAVE_ISA_V4
  bool v4 = true;
#else
  bool v4 = false;
#endif
  // (the value in any case: PFSPH_ISA=X86-64-V3 is x86-64-v3)
  if (want && *want && strcasecmp(want, "auto") != 0) {
    if (strcasecmp(want, "baseline") == 0) return false;
    if (strcasecmp(want, "x86-64-v3") == 0) v4 = false;
    else if (strcasecmp(want, "x86-64-v4") != 0 && root)
      utils::logmesg(l, "pfsph: WARNING: PFSPH_ISA='{}' is not auto, baseline, x86-64-v3 or x86-64-v4; using auto\n",
                     want);
  }
  __builtin_cpu_init();
  const bool cpu_v3 = __builtin_cpu_supports("x86-64-v3"), cpu_v4 = __builtin_cpu_supports("x86-64-v4");
  if (want && root) {
    if (strcasecmp(want, "x86-64-v4") == 0 && !cpu_v4)
      utils::logmesg(l, "pfsph: WARNING: PFSPH_ISA=x86-64-v4, but this CPU lacks it; using {}\n",
                     v3 && cpu_v3 ? "x86-64-v3" : "the baseline build");
    if (strcasecmp(want, "x86-64-v3") == 0 && !cpu_v3)
      utils::logmesg(l, "pfsph: WARNING: PFSPH_ISA=x86-64-v3, but this CPU lacks it; using the baseline build\n");
  }
  if (v4 && cpu_v4 && register_variant(lmp, regfunc, "x86-64-v4", root)) return true;
  if (v3 && cpu_v3 && register_variant(lmp, regfunc, "x86-64-v3", root)) return true;
  if ((v3 && cpu_v3) || (v4 && cpu_v4)) {
    if (root) utils::logmesg(l, "pfsph: WARNING: no faster copy could be loaded; using the baseline build\n");
  }
  return false;
}
#endif

extern "C" __attribute__((visibility("default"))) void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  // a second load into the same LAMMPS instance (LAMMPS_PLUGIN_PATH names this folder twice: the
  // lammps wheel's launcher adds it in front of the path it inherits, and a parent process that
  // imported lammps has it there already) registers nothing new; without this its messages came
  // twice.  (Another LAMMPS instance in the process has its own style maps: it is registered.)
  auto *l = (LAMMPS *) lmp;
  if (l->force && l->force->pair_map && l->force->pair_map->count("pfsph")) {
    if (l->comm->me == 0)
      utils::logmesg(l, "pfsph: the plugin is registered in this LAMMPS already (its folder is in "
                        "LAMMPS_PLUGIN_PATH more than once, or a plugin load named it); this load adds nothing\n");
    return;
  }
#ifdef PFSPH_HAVE_ISA_VARIANTS
  if (hand_over_to_variant(lmp, regfunc)) return;
#endif
  // (in the copy that registers the styles, so once)
  const char *sums = std::getenv("PFSPH_SUM_VECTORS");
  if (pfsph::ExactSum::vectors_requested(sums) == -2 && l->comm->me == 0)
    utils::logmesg(l,
                   "pfsph: WARNING: PFSPH_SUM_VECTORS='{}' is not auto, wide or narrow; using auto ({} vectors on "
                   "this CPU)\n",
                   sums, pfsph::ExactSum::wide_vectors() ? "wide" : "128-bit");
  auto reg = (lammpsplugin_regfunc) regfunc;
  add(reg, lmp, handle, "pair", "pfsph", "p-F JST-CSPH corrected-kernel solid pair style",
      (lammpsplugin_factory1 *) &pair_pfsph_creator, nullptr);
  add(reg, lmp, handle, "pair", "pfsph/omp", "pair_style pfsph with OpenMP-threaded particle loops",
      (lammpsplugin_factory1 *) &pair_pfsph_omp_creator, nullptr);
  add(reg, lmp, handle, "fix", "PFSPH_STATE", "pfsph per-particle state (internal)", nullptr,
      (lammpsplugin_factory2 *) &fix_creator<FixPfsphState>);
  add(reg, lmp, handle, "fix", "pfsph/integrate", "pfsph time integration (TVD-RK2, SSP-RK3, leapfrog)", nullptr,
      (lammpsplugin_factory2 *) &fix_creator<FixPfsphIntegrate>);
  add(reg, lmp, handle, "fix", "pfsph/velocity", "pfsph prescribed velocity", nullptr,
      (lammpsplugin_factory2 *) &fix_creator<FixPfsphVelocity>);
  add(reg, lmp, handle, "fix", "pfsph/traction", "pfsph surface traction or pressure", nullptr,
      (lammpsplugin_factory2 *) &fix_creator<FixPfsphTraction>);
  add(reg, lmp, handle, "fix", "pfsph/symmetry", "pfsph mirror-ghost symmetry planes", nullptr,
      (lammpsplugin_factory2 *) &fix_creator<FixPfsphSymmetry>);
  add(reg, lmp, handle, "fix", "pfsph/contact", "pfsph penalty contact between unbonded particles", nullptr,
      (lammpsplugin_factory2 *) &fix_creator<FixPfsphContact>);
  add(reg, lmp, handle, "command", "pfsph/set", "set the pfsph deformation gradient",
      (lammpsplugin_factory1 *) &command_pfsph_set_creator, nullptr);
  add(reg, lmp, handle, "compute", "pfsph/global", "pfsph energies, momenta, min J", nullptr,
      (lammpsplugin_factory2 *) &compute_creator<ComputePfsphGlobal>);
  add(reg, lmp, handle, "compute", "pfsph/atom", "pfsph per-particle diagnostics", nullptr,
      (lammpsplugin_factory2 *) &compute_creator<ComputePfsphAtom>);
}

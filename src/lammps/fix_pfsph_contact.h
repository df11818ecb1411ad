/* pfsph -- fix pfsph/contact: a penalty contact between particles that no reference bond joins.
 *
 *   fix ID group pfsph/contact [stiffness kc] [distance d]
 *
 * Two particles of the group whose reference positions are at least the kernel support 2h apart
 * (so joined by no bond: of two bodies, or of one body folded onto itself) and whose current
 * distance r is below d (default the particle spacing dx) repel each other with
 *   f = k (d - r) along the line between them,   k = kc rho_min c_max^2 dx^(D-2),
 * rho_min the smallest density and c_max the fastest p-wave speed of the materials (kc default
 * 0.25: a contact's frequency within the step's stability limit); the contact energy
 * 1/2 k (d - r)^2 is the fix's scalar.  Each particle's contact forces are summed in the order of
 * its neighbours' IDs, so the trajectory is the same bits on any number of ranks.  A LAMMPS
 * post_force fix: fix pfsph/integrate applies it at every stage, after the projection of each
 * body's own forces, and counts its work in W_ext (docs/fix_pfsph_contact.md). */
#ifdef FIX_CLASS
#else
#ifndef PFSPH_FIX_PFSPH_CONTACT_H
#define PFSPH_FIX_PFSPH_CONTACT_H

#include "fix.h"

#include <string>
#include <utility>
#include <vector>

namespace LAMMPS_NS {

class FixPfsphContact : public Fix {
 public:
  FixPfsphContact(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  void post_run() override;
  double compute_scalar() override;
  double compute_vector(int) override;

 private:
  void find_candidates();
  void warn_reneighbouring();
  double kc_ = 0.25;            // stiffness factor (keyword stiffness)
  double distance_ = 0.0;       // contact distance (keyword distance; 0: the particle spacing)
  double k_ = 0.0, d_ = 0.0;    // in use (init)
  double support_ = 0.0;        // reference distance from which two particles are not bonded
  class PairPfsph *pair_ = nullptr;
  class FixPfsphState *state_ = nullptr;
  double energy_ = 0.0;     // rank-local contact energy of the last call
  double pairs_ = 0.0;      // rank-local particles in contact (counted from each side)
  double closest_ = 0.0;    // rank-local smallest r / d of a contact (1: none)
  // the pairs that can touch before the next reneighbouring (find_candidates): the owned particles
  // cand_i_[c] with partners, whose local indices are cand_j_[cand_first_[c] .. cand_first_[c+1]),
  // in ID order
  std::vector<int> cand_i_, cand_first_, cand_j_;
  long candidates_epoch_ = -1;                      // the state's bond epoch they were found at
  bigint danger_at_setup_ = 0;                      // LAMMPS's dangerous builds before this run
  std::string warned_neigh_;                        // the neigh_modify setting last warned about
  std::vector<int> bin_head_, bin_next_;            // scratch: the bins' particle chains
  std::vector<std::pair<tagint, int>> touching_;    // scratch: one particle's partners, by ID
};

}    // namespace LAMMPS_NS
#endif
#endif

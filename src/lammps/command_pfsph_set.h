/* pfsph -- command pfsph/set: set the deformation gradient of particles after the reference
 * configuration exists (after a 'run 0'), for initial data such as a pre-strain.
 *
 *   pfsph/set group-ID keyword value ...
 *     Fxx ... Fzz  number or v_name (atom-style variable)     one component of F
 *     F positions                                             F = I + grad u from the current
 *                                                             positions (corrected gradient)
 * Typical use: run 0; displace_atoms all move v_ux v_uy v_uz; pfsph/set all F positions */
#ifdef COMMAND_CLASS
#else
#ifndef PFSPH_COMMAND_PFSPH_SET_H
#define PFSPH_COMMAND_PFSPH_SET_H

#include "command.h"

namespace LAMMPS_NS {

class PfsphSet : public Command {
 public:
  PfsphSet(class LAMMPS *lmp) : Command(lmp) {}
  void command(int, char **) override;
};

}    // namespace LAMMPS_NS
#endif
#endif

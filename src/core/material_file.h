/* pfsph core -- material files (potentials/NAME.pfsph) and the parameters of a pair_coeff line.
 *
 *   units si              # first keyword: the unit style the numbers are in
 *   model neohookean      # linear | neohookean
 *   rho 1100              # and E nu, or mu kappa (Material's parameter keys)
 *   E 17e6
 *   nu 0.45
 * '#' starts a comment.  Errors throw std::invalid_argument naming the file, the line and the key. */
#ifndef PFSPH_CORE_MATERIAL_FILE_H
#define PFSPH_CORE_MATERIAL_FILE_H

#include "material.h"

#include <cstdlib>
#include <istream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>

namespace pfsph {

// a material as given: a model name and its parameters (Material::is_parameter keys)
struct MaterialSpec {
  std::string model;
  std::map<std::string, double> par;
};

// a floating-point value of a keyword, or an invalid_argument naming it
inline double parse_number(const std::string &where, const std::string &key, const std::string &val)
{
  const char *s = val.c_str();
  char *end = nullptr;
  const double x = std::strtod(s, &end);
  if (val.empty() || end != s + val.size())
    throw std::invalid_argument(where + ": the value of " + key + " must be a floating point number, got '" + val +
                                "'");
  return x;
}

// the model and parameters of a material file; its first keyword must be 'units <unit_style>'
inline MaterialSpec parse_material_file(std::istream &in, const std::string &fname, const std::string &unit_style)
{
  MaterialSpec spec;
  std::string line;
  bool have_units = false;
  int lineno = 0;
  while (std::getline(in, line)) {
    lineno++;
    auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    std::istringstream ls(line);
    std::string key, val;
    if (!(ls >> key)) continue;
    const std::string where = fname + " line " + std::to_string(lineno);
    if (!(ls >> val)) throw std::invalid_argument(where + ": keyword " + key + " has no value");
    if (!have_units) {
      if (key != "units") throw std::invalid_argument(fname + " must start with 'units <style>', found " + key);
      if (val != unit_style)
        throw std::invalid_argument(fname + " is in units " + val + ", the simulation uses units " + unit_style);
      have_units = true;
    } else if (key == "model") {
      spec.model = val;
    } else if (Material::is_parameter(key)) {
      spec.par[key] = parse_number(where, key, val);
    } else {
      throw std::invalid_argument(where + ": unknown material keyword " + key);
    }
  }
  if (!have_units) throw std::invalid_argument(fname + " has no 'units' line");
  return spec;
}

}    // namespace pfsph
#endif

/* pfsph -- the C interface of LAMMPS's plugin loader, declared from the LAMMPS documentation
 * of plugins ("Writing plugins"): the wheel does not ship lammpsplugin.h.  This is an ABI
 * (a struct of strings, a creator function pointer and the DSO handle, and one entry point). */
#ifndef PFSPH_LAMMPSPLUGIN_ABI_H
#define PFSPH_LAMMPSPLUGIN_ABI_H

extern "C" {
typedef void *(lammpsplugin_factory1) (void *);
typedef void *(lammpsplugin_factory2) (void *, int, char **);

typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;
} lammpsplugin_t;

typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
}

#endif

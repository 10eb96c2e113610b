/* dtsim core, internal: what the YAML reader (dt_yaml.c) and the
 * source-keeping writer (dt_yaml_keep.c) share.  Private to core/. */
#ifndef DT_YAML_INTERNAL_H
#define DT_YAML_INTERNAL_H

#include "dt_node.h"

/* FNV-1a hash of a scalar's text: a node remembers the hash of its text as
 * loaded (dtNode.h0), so a change made in place to its str is seen. */
static inline unsigned long dt_yaml_text_hash(const char *s) {
  unsigned long h = 14695981039346656037UL;
  for (; s && *s; s++) h = (h ^ (unsigned char)*s) * 1099511628211UL;
  return h;
}

/* The document's source text with the changes made since loading (see
 * dt_doc_write in dt_node.h): a malloc'd string, or NULL when the document
 * has no source, used aliases, or a change cannot be placed in the text
 * (the caller then writes the tree plainly). */
char *dt_yaml_keep(const dtDoc *d);

#endif

// toml++'s implementation, compiled once, here, for every adaptune file that
// includes config/toml.h (they see its declarations alone: TOML_HEADER_ONLY=0),
// instead of linking its shared library: one less to load at every start of
// the program (issue 19, item 7).
#define TOML_IMPLEMENTATION
#include "config/toml.h"

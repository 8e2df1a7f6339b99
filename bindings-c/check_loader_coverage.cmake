# Test `c_loader_coverage`, run with `cmake -P`: every CAC_API function declared in cac.h
# (-DHEADER=...) has an entry in the loader's table (-DLOADER=.../cac_loader.c), and the
# table names nothing the header lacks.
cmake_minimum_required(VERSION 3.18)

file(READ ${HEADER} header)
file(READ ${LOADER} loader)
string(REGEX MATCHALL "CAC_API[^;(]*[ *]cac_[a-z0-9_]+\\(" decls "${header}")
set(declared)
foreach(decl ${decls})
  string(REGEX REPLACE ".*[ *]cac_([a-z0-9_]+)\\($" "\\1" name "${decl}")
  list(APPEND declared ${name})
endforeach()
string(REGEX MATCHALL "CAC_LOADER_ENTRY\\([a-z0-9_]+\\)," entries "${loader}")
set(loaded)
foreach(entry ${entries})
  string(REGEX REPLACE "CAC_LOADER_ENTRY\\(([a-z0-9_]+)\\)," "\\1" name "${entry}")
  list(APPEND loaded ${name})
endforeach()

set(missing ${declared})
list(REMOVE_ITEM missing ${loaded})
set(extra ${loaded})
list(REMOVE_ITEM extra ${declared})
list(LENGTH declared n)
if(n EQUAL 0)
  message(FATAL_ERROR "no CAC_API function found in ${HEADER}")
endif()
if(missing OR extra)
  message(FATAL_ERROR "cac_loader.c is out of date with cac.h: missing from the table: "
                      "${missing}; not in cac.h: ${extra}")
endif()
message(STATUS "cac_loader covers all ${n} functions of cac.h")

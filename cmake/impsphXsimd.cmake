# Debian's xsimd 8.1 package config lists "xtl" in the xsimd target's link interface without
# creating it; without xtl installed the link line gets -lxtl and fails. xsimd only needs xtl for
# its xtl::xcomplex support, which impsph does not use, so an empty stand-in target is enough.
find_package(xsimd 8.1 REQUIRED)
if(NOT TARGET xtl)
  find_package(xtl QUIET)
endif()
if(NOT TARGET xtl)
  add_library(xtl INTERFACE IMPORTED)
endif()

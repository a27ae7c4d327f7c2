# find_package(r2r-driver): the imported target r2r::r2r-driver (libr2r-driver and include/r2r/driver.h).
include("${CMAKE_CURRENT_LIST_DIR}/r2r-driver-targets.cmake")

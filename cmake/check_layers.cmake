# cmake -DLAYER=<layer> -DFOLDER=<folder> -P cmake/check_layers.cmake: the include check of
# cmake/layers.cmake on one folder (the layers.check test runs it on a folder that breaks the rule).
include(${CMAKE_CURRENT_LIST_DIR}/layers.cmake)
decouple_check_includes(${LAYER} ${FOLDER})
message(STATUS "${FOLDER}: includes follow the layering of ${LAYER}")

# The project's layering, enforced at configure time (README "Layout" names the same table).
#
# Every library is one folder: src/<layer>/ or infer/<layer>/, and train/. DECOUPLE_LAYER_<name>
# lists what that layer may depend on, directly or not; decouple_library() refuses any other
# dependency, and decouple_check_includes() refuses an #include "<folder>/..." of a layer that is
# not on the list (an include path alone would let a header of `synth` into the runtime).
set(DECOUPLE_LAYERS core motion formats synth features decoupling metrics config data runtime files render cli python train)
set(DECOUPLE_LAYER_core "")
set(DECOUPLE_LAYER_motion core)
set(DECOUPLE_LAYER_formats motion core)
set(DECOUPLE_LAYER_synth motion core)
set(DECOUPLE_LAYER_features motion core)
set(DECOUPLE_LAYER_decoupling motion core)
set(DECOUPLE_LAYER_metrics features motion core)
set(DECOUPLE_LAYER_config core)
set(DECOUPLE_LAYER_data config features synth motion core)
set(DECOUPLE_LAYER_runtime decoupling features formats motion core)
set(DECOUPLE_LAYER_files runtime config decoupling features formats motion core)
set(DECOUPLE_LAYER_render motion core)
set(DECOUPLE_LAYER_cli files runtime render data config synth metrics decoupling features formats motion core)
set(DECOUPLE_LAYER_python files runtime config decoupling features formats motion core)
set(DECOUPLE_LAYER_train data runtime config synth metrics decoupling features formats motion core)

# decouple_check_includes(LAYER FOLDER): every #include "x/..." in FOLDER's .h and .cpp files
# names LAYER itself or a layer it may depend on. Used at configure time and by the layers.check
# test (cmake -P cmake/check_layers.cmake), which shows a violating include is refused.
function(decouple_check_includes layer folder)
  set(allowed ${layer} ${DECOUPLE_LAYER_${layer}})
  file(GLOB files ${folder}/*.h ${folder}/*.cpp)
  foreach(file ${files})
    file(STRINGS ${file} includes REGEX "^[ \t]*#[ \t]*include[ \t]+\"[a-z_]+/")
    foreach(line ${includes})
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]+\"([a-z_]+)/.*" "\\1" used "${line}")
      list(FIND DECOUPLE_LAYERS ${used} known)
      list(FIND allowed ${used} ok)
      if(known GREATER -1 AND ok EQUAL -1)
        message(FATAL_ERROR "${file}: error: the ${layer} layer may not include \"${used}/...\" "
                            "(${layer} may depend on: ${DECOUPLE_LAYER_${layer}}; see cmake/layers.cmake)")
      endif()
    endforeach()
  endforeach()
endfunction()

# decouple_library(LAYER SOURCES ... [DEPENDS layer...] [LIBRARIES target...] [PUBLIC_LIBRARIES
# target...] [FOLDER dir]): the static library decouple_<LAYER> of the folder <current>/<LAYER>
# (or FOLDER). DEPENDS are project layers (linked PUBLIC, checked against
# the table above); LIBRARIES are outside targets linked PRIVATE, PUBLIC_LIBRARIES ones linked PUBLIC.
# decouple_check_depends(LAYER dep...): every dep is a layer LAYER may depend on.
function(decouple_check_depends layer)
  foreach(dep ${ARGN})
    list(FIND DECOUPLE_LAYER_${layer} ${dep} ok)
    if(ok EQUAL -1)
      message(FATAL_ERROR "decouple_${layer}: error: may not depend on decouple_${dep} "
                          "(${layer} may depend on: ${DECOUPLE_LAYER_${layer}}; see cmake/layers.cmake)")
    endif()
  endforeach()
endfunction()

function(decouple_library layer)
  cmake_parse_arguments(ARG "" "FOLDER" "SOURCES;DEPENDS;LIBRARIES;PUBLIC_LIBRARIES" ${ARGN})
  if(NOT ARG_FOLDER)
    set(ARG_FOLDER ${CMAKE_CURRENT_SOURCE_DIR}/${layer})
  endif()
  decouple_check_depends(${layer} ${ARG_DEPENDS})
  decouple_check_includes(${layer} ${ARG_FOLDER})
  add_library(decouple_${layer} STATIC ${ARG_SOURCES})
  list(TRANSFORM ARG_DEPENDS PREPEND decouple_)
  target_link_libraries(decouple_${layer} PUBLIC ${ARG_DEPENDS} ${ARG_PUBLIC_LIBRARIES} PRIVATE ${ARG_LIBRARIES} decouple_settings)
endfunction()

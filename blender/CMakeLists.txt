# The Blender add-on as a zip Blender installs from Edit > Preferences > Add-ons > Install (3.x)
# or as an extension (4.2+): the add-on's Python files and manifest, the decouple module built
# here, and the shipped model, in one folder decouple_layers/.
#   cmake --build build --target blender_addon   ->   build/decouple_layers.zip
set(DECOUPLE_ADDON_FILES __init__.py layers.py pipeline.py quats.py rig.py blender_manifest.toml)
set(stage ${CMAKE_CURRENT_BINARY_DIR}/stage)
set(zip ${PROJECT_BINARY_DIR}/decouple_layers.zip)
set(sources "")
foreach(f ${DECOUPLE_ADDON_FILES})
  list(APPEND sources ${CMAKE_CURRENT_SOURCE_DIR}/decouple_layers/${f})
endforeach()
set(model ${PROJECT_SOURCE_DIR}/models/cmu-neutral-300.dcm)
add_custom_command(
  OUTPUT ${zip}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/decouple_layers
  COMMAND ${CMAKE_COMMAND} -E copy ${sources} ${model} $<TARGET_FILE:decouple_python> ${stage}/decouple_layers/
  # Written beside the target and renamed into place, so a failed build leaves no half zip.
  COMMAND ${CMAKE_COMMAND} -E chdir ${stage} ${CMAKE_COMMAND} -E tar cf ${zip}.part --format=zip decouple_layers
  COMMAND ${CMAKE_COMMAND} -E rename ${zip}.part ${zip}
  DEPENDS ${sources} ${model} decouple_python
  COMMENT "Packing the Blender add-on: ${zip}"
  VERBATIM)
add_custom_target(blender_addon ALL DEPENDS ${zip})
install(FILES ${zip} DESTINATION share/decouple)  # for Blender's Install from Disk

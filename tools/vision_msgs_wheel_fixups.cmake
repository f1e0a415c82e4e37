# Included after project() (CMAKE_PROJECT_INCLUDE) by tools/build_vision_msgs.py: adapts the PyPI ROS 2 wheels'
# CMake exports to this machine. Each wheel's export_<pkg>__rosidl_generator_pyExport.cmake names the Python and
# NumPy include folders of the machine that built the wheels (/opt/python/cp311-cp311/...), which CMake refuses
# at generate time when they do not exist here. The messages generated here get this venv's own Python and
# NumPy include folders (rosidl_generator_py adds them to the target), so the missing ones are dropped.
function(_pn_drop_missing_interface_include_directories)
  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs "${_target}" INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_kept "")
    set(_dropped "")
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _kept "${_dir}")
      else()
        list(APPEND _dropped "${_dir}")
      endif()
    endforeach()
    if(_dropped)
      message(STATUS "vision_msgs_wheel_fixups: ${_target}: dropped missing include folders ${_dropped}")
      set_target_properties("${_target}" PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endforeach()
endfunction()

# At the end of the top-level CMakeLists.txt, once rosidl_generate_interfaces() has imported every target.
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _pn_drop_missing_interface_include_directories)

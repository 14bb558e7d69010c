# The ROS 2 Jazzy wheels on PyPI are built in a manylinux container, and some
# exported targets (e.g. std_msgs::std_msgs__rosidl_generator_py) name that
# container's Python and NumPy include directories
# (/opt/python/cp311-cp311/include/python3.11 and
# /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include),
# which do not exist on a user's machine. CMake then fails its generate step.
#
# delta_fix_wheel_include_dirs() rewrites every such path of every imported
# target of this directory to the matching directory of the Python (and NumPy)
# that builds this package, and stops with an error if any other include directory of an
# imported target is missing (so the build never half-succeeds silently).
# On a regular ROS 2 install (apt, source) no path matches and nothing changes.
function(delta_fix_wheel_include_dirs)
  if(NOT Python3_INCLUDE_DIRS OR NOT EXISTS "${Python3_INCLUDE_DIRS}")
    message(FATAL_ERROR
      "delta_msgs: Python3 development headers not found (Python3_INCLUDE_DIRS="
      "'${Python3_INCLUDE_DIRS}'). Install python3-dev for ${Python3_EXECUTABLE}.")
  endif()
  get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  set(_fixed 0)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new_dirs "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^/opt/python/cp[0-9]+-cp[0-9]+/include/python" AND NOT EXISTS "${_dir}")
        list(APPEND _new_dirs "${Python3_INCLUDE_DIRS}")
        set(_changed TRUE)
      elseif(_dir MATCHES "^/opt/python/.*/site-packages/numpy/.*include" AND NOT EXISTS "${_dir}")
        if(NOT Python3_NumPy_INCLUDE_DIRS OR NOT EXISTS "${Python3_NumPy_INCLUDE_DIRS}")
          message(FATAL_ERROR "delta_msgs: NumPy headers not found for ${Python3_EXECUTABLE}")
        endif()
        list(APPEND _new_dirs "${Python3_NumPy_INCLUDE_DIRS}")
        set(_changed TRUE)
      else()
        if(NOT _dir MATCHES "\\$<" AND NOT EXISTS "${_dir}")
          message(FATAL_ERROR
            "delta_msgs: imported target ${_target} names the missing include directory "
            "'${_dir}'. The ROS installation under CMAKE_PREFIX_PATH looks broken.")
        endif()
        list(APPEND _new_dirs "${_dir}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new_dirs)
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new_dirs}")
      math(EXPR _fixed "${_fixed} + 1")
    endif()
  endforeach()
  message(STATUS "delta_msgs: rewrote the manylinux Python/NumPy include paths of ${_fixed} imported target(s)")
endfunction()

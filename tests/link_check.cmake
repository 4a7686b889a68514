# Link check: proves that a library (swarm_robot_agent) links neither Fast DDS nor Box2D.
#
# Two modes in one file:
# - include()d at configure time (from tests/CMakeLists.txt): defines
#   swarm_add_link_check(<target> <test name>). At the end of the top-level configure it walks the
#   target's link closure (LINK_LIBRARIES and INTERFACE_LINK_LIBRARIES, recursively, through
#   aliases, generator expressions and imported targets' library files) and writes it, one entry a
#   line, to <build>/link_check/<target>_link_closure.txt. It registers a CTest that runs this file
#   in script mode.
# - cmake -P tests/link_check.cmake -DCLOSURE_FILE=<file> -DLIBRARY=<lib.a> -DNM=<nm>
#   [-DFORBIDDEN_LINK_REGEX=...] [-DFORBIDDEN_SYMBOL_REGEX=...]: fails when (a) an entry of the
#   closure file names a forbidden library or target, or (b) `nm -C --undefined-only` of LIBRARY
#   lists a forbidden symbol.

# Libraries and targets of Fast DDS (fastrtps, fastcdr, fastdds) and Box2D.
set(SWARM_LINK_CHECK_FORBIDDEN_LINKS "(fastrtps|fastcdr|fastdds|box2d)")
# Demangled symbols of Fast DDS (eprosima::) and Box2D (b2World, b2Body::..., b2Vec2, ...).
set(SWARM_LINK_CHECK_FORBIDDEN_SYMBOLS "(eprosima::|(^|[^A-Za-z0-9_])b2[A-Z_])")

if(NOT CMAKE_SCRIPT_MODE_FILE)
  # ---- configure mode ---------------------------------------------------------------------------

  # Appends to `out_var` every entry of the link closure of `item` not yet in `visited_var`.
  function(_swarm_link_closure item visited_var out_var)
    set(visited ${${visited_var}})
    set(out ${${out_var}})
    # "::@(dir-id)" ... "::@" bracket entries added by target_link_libraries() from another
    # directory; they are markers, not libraries.
    if(item IN_LIST visited OR item MATCHES "^::@")
      return()
    endif()
    list(APPEND visited "${item}")
    list(APPEND out "${item}")

    # Generator expressions and plain names: recurse into every token that names a target.
    if(item MATCHES "\\$<" OR NOT TARGET "${item}")
      if(item MATCHES "\\$<")
        string(REGEX MATCHALL "[A-Za-z0-9_.+/-]+(::[A-Za-z0-9_.+/-]+)*" tokens "${item}")
        foreach(token IN LISTS tokens)
          if(TARGET "${token}")
            _swarm_link_closure("${token}" visited out)
          endif()
        endforeach()
      endif()
      set(${visited_var} ${visited} PARENT_SCOPE)
      set(${out_var} ${out} PARENT_SCOPE)
      return()
    endif()

    get_target_property(aliased "${item}" ALIASED_TARGET)
    if(aliased)
      _swarm_link_closure("${aliased}" visited out)
      set(${visited_var} ${visited} PARENT_SCOPE)
      set(${out_var} ${out} PARENT_SCOPE)
      return()
    endif()

    get_target_property(imported "${item}" IMPORTED)
    set(properties INTERFACE_LINK_LIBRARIES)
    if(imported)
      get_target_property(configs "${item}" IMPORTED_CONFIGURATIONS)
      set(suffixes "")
      if(configs)
        foreach(config IN LISTS configs)
          string(TOUPPER "${config}" config)
          list(APPEND suffixes "_${config}")
        endforeach()
      endif()
      foreach(suffix "" ${suffixes})
        list(APPEND properties IMPORTED_LINK_INTERFACE_LIBRARIES${suffix}
          IMPORTED_LINK_DEPENDENT_LIBRARIES${suffix})
        # The library files themselves, so a renamed target still shows its file name.
        foreach(location IMPORTED_LOCATION${suffix} IMPORTED_IMPLIB${suffix})
          get_target_property(file "${item}" ${location})
          if(file)
            list(APPEND out "${file}")
          endif()
        endforeach()
      endforeach()
    else()
      list(APPEND properties LINK_LIBRARIES)
    endif()

    foreach(property IN LISTS properties)
      get_target_property(deps "${item}" ${property})
      if(deps)
        foreach(dep IN LISTS deps)
          _swarm_link_closure("${dep}" visited out)
        endforeach()
      endif()
    endforeach()
    set(${visited_var} ${visited} PARENT_SCOPE)
    set(${out_var} ${out} PARENT_SCOPE)
  endfunction()

  # Writes the link closure of `target` to `file`, one entry a line.
  function(swarm_write_link_closure target file)
    set(visited "")
    set(closure "")
    _swarm_link_closure("${target}" visited closure)
    list(REMOVE_DUPLICATES closure)
    string(REPLACE ";" "\n" text "${closure}")
    file(WRITE "${file}" "${text}\n")
  endfunction()

  # Registers CTest `test_name` checking that `target` links neither Fast DDS nor Box2D; an
  # optional third and fourth argument replace the forbidden link and symbol regexes.
  function(swarm_add_link_check target test_name)
    set(extra "")
    if(ARGC GREATER 2)
      list(APPEND extra "-DFORBIDDEN_LINK_REGEX=${ARGV2}")
    endif()
    if(ARGC GREATER 3)
      list(APPEND extra "-DFORBIDDEN_SYMBOL_REGEX=${ARGV3}")
    endif()
    set(closure_file "${CMAKE_BINARY_DIR}/link_check/${target}_link_closure.txt")
    # Walk the closure once every CMakeLists.txt has run, so later target_link_libraries() calls
    # (from any directory) are seen too.
    cmake_language(EVAL CODE "
      cmake_language(DEFER DIRECTORY [[${CMAKE_SOURCE_DIR}]]
        CALL swarm_write_link_closure [[${target}]] [[${closure_file}]])")
    add_test(NAME "${test_name}"
      COMMAND ${CMAKE_COMMAND}
        -DCLOSURE_FILE=${closure_file}
        -DLIBRARY=$<TARGET_FILE:${target}>
        -DNM=${CMAKE_NM}
        ${extra}
        -P ${CMAKE_CURRENT_FUNCTION_LIST_FILE})
  endfunction()
  return()
endif()

# ---- script mode --------------------------------------------------------------------------------

foreach(var CLOSURE_FILE LIBRARY NM)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "link check: -D${var}=... is required")
  endif()
endforeach()
if(NOT DEFINED FORBIDDEN_LINK_REGEX)
  set(FORBIDDEN_LINK_REGEX "${SWARM_LINK_CHECK_FORBIDDEN_LINKS}")
endif()
if(NOT DEFINED FORBIDDEN_SYMBOL_REGEX)
  set(FORBIDDEN_SYMBOL_REGEX "${SWARM_LINK_CHECK_FORBIDDEN_SYMBOLS}")
endif()

# (a) The transitive link interface names no forbidden target or library.
if(NOT EXISTS "${CLOSURE_FILE}")
  message(FATAL_ERROR "link check: ${CLOSURE_FILE} missing; re-run cmake configure")
endif()
file(STRINGS "${CLOSURE_FILE}" closure)
list(LENGTH closure closure_size)
if(closure_size EQUAL 0)
  message(FATAL_ERROR "link check: ${CLOSURE_FILE} is empty")
endif()
set(bad_links "")
foreach(entry IN LISTS closure)
  string(TOLOWER "${entry}" lower)
  if(lower MATCHES "${FORBIDDEN_LINK_REGEX}")
    list(APPEND bad_links "${entry}")
  endif()
endforeach()

# (b) The built library has no undefined symbol of Fast DDS or Box2D.
if(NOT EXISTS "${LIBRARY}")
  message(FATAL_ERROR "link check: ${LIBRARY} missing; build it first")
endif()
execute_process(COMMAND "${NM}" -C --undefined-only "${LIBRARY}"
  RESULT_VARIABLE nm_result OUTPUT_VARIABLE nm_output ERROR_VARIABLE nm_error)
if(NOT nm_result EQUAL 0)
  message(FATAL_ERROR "link check: ${NM} failed on ${LIBRARY}: ${nm_error}")
endif()
string(REPLACE ";" "\\;" nm_output "${nm_output}")
string(REPLACE "\n" ";" nm_lines "${nm_output}")
set(undefined_count 0)
set(bad_symbols "")
foreach(line IN LISTS nm_lines)
  # Undefined symbol lines read "                 U <symbol>" (weak ones "w" or "v").
  if(line MATCHES "^ *[UwvV] +(.+)$")
    math(EXPR undefined_count "${undefined_count} + 1")
    set(symbol "${CMAKE_MATCH_1}")
    if(symbol MATCHES "${FORBIDDEN_SYMBOL_REGEX}")
      list(APPEND bad_symbols "${symbol}")
    endif()
  endif()
endforeach()
if(undefined_count EQUAL 0)
  message(FATAL_ERROR "link check: no undefined symbols parsed from ${LIBRARY}; nm output format?")
endif()

if(bad_links OR bad_symbols)
  set(bad_links_text "(none)")
  set(bad_symbols_text "(none)")
  if(bad_links)
    list(JOIN bad_links "\n  " bad_links_text)
  endif()
  if(bad_symbols)
    list(JOIN bad_symbols "\n  " bad_symbols_text)
  endif()
  message(FATAL_ERROR "link check FAILED for ${LIBRARY}\n"
    "forbidden link entries (${CLOSURE_FILE}):\n  ${bad_links_text}\n"
    "forbidden undefined symbols:\n  ${bad_symbols_text}")
endif()
message(STATUS "link check passed: ${closure_size} link entries, ${undefined_count} undefined "
  "symbols, none from Fast DDS or Box2D")

#pragma once
// Field lists. Every plain struct that crosses a process boundary or is copied field by field
// (the sensor frame, the command and their parts, telemetry, the robot spec, the firmware wire
// messages) lists its members once, beside its declaration, as an X-macro:
//
//   #define SWARM_POSE_FIELDS(FIELD, BOUNDED) FIELD(x_m) FIELD(y_m) FIELD(theta_rad)
//
// FIELD(name) is one value: a number, a flag, or a struct with a list of its own.
// BOUNDED(name, most, ...) is a value with a bound: a sequence or a string of at most `most`
// elements (further bounds are its elements'), an enumeration whose last value is `most`, or an
// integer of at most `most`. The DDS conversion (idl/src/convert.cpp), the firmware wire codec
// (robot_agent/src/firmware/wire.cpp, in list order) and copy_all_but_messages() expand the
// lists; none names a field itself. SWARM_CHECK_FIELD_LIST makes a member left out of its list
// a compile error.

#include <cstddef>
#include <utility>

namespace swarm::fields {

/// Converts to any type (declared only: for brace-initialisation tests in unevaluated context).
struct AnyValue {
  template <typename T>
  operator T() const;
};

template <typename T, typename... A>
constexpr auto initialisable(int) -> decltype(T{std::declval<A>()...}, bool()) {
  return true;
}
template <typename T, typename... A>
constexpr bool initialisable(long) {
  return false;
}

/// Members of the aggregate T: the most values it can be brace-initialised with.
template <typename T, typename... A>
constexpr std::size_t member_count() {
  if constexpr (initialisable<T, A..., AnyValue>(0)) {
    return member_count<T, A..., AnyValue>();
  } else {
    return sizeof...(A);
  }
}

}  // namespace swarm::fields

/// One for each entry of a field list (SWARM_FIELD_COUNT).
#define SWARM_FIELD_COUNT_ONE(...) +1
/// Entries of a field list: SWARM_FIELD_COUNT(SWARM_POSE_FIELDS) is 3.
#define SWARM_FIELD_COUNT(LIST) (0 LIST(SWARM_FIELD_COUNT_ONE, SWARM_FIELD_COUNT_ONE))
/// Fails the build when `Type` has a member its list `LIST` does not name.
#define SWARM_CHECK_FIELD_LIST(Type, LIST)                                             \
  static_assert(::swarm::fields::member_count<Type>() == SWARM_FIELD_COUNT(LIST), \
                #LIST " must name every member of " #Type)

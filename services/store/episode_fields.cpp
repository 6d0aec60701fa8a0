// Episode fields: the table, each line made from a pointer to the member it names (its kind
// follows from the member's type).
#include "services/store/episode_fields.hpp"

#include <type_traits>

namespace isac::store {

namespace {

// The class and the type of a pointer to a data member.
template <typename P>
struct MemberTraits;
template <typename C, typename T>
struct MemberTraits<T C::*> {
  using Class = C;
  using Type = T;
};

// The kind a C++ type is kept as.
template <typename T>
constexpr FieldKind kind_of() {
  if constexpr (std::is_same_v<T, uint64_t>) {
    return FieldKind::kU64Text;
  } else if constexpr (std::is_same_v<T, double>) {
    return FieldKind::kReal;
  } else if constexpr (std::is_same_v<T, std::string>) {
    return FieldKind::kText;
  } else {
    static_assert(std::is_integral_v<T> && std::is_signed_v<T>, "an episode field is uint64, integer, double or text");
    return FieldKind::kInteger;
  }
}

// The member `Member` of an episode (E: Episode or const Episode): one of Episode's own, or of
// its sim::EpisodeResult.
template <auto Member, typename E>
auto& member(E& e) {
  using Class = typename MemberTraits<decltype(Member)>::Class;
  if constexpr (std::is_same_v<Class, Episode>) {
    return e.*Member;
  } else {
    static_assert(std::is_same_v<Class, sim::EpisodeResult>, "an episode field is Episode's or EpisodeResult's");
    return e.result.*Member;
  }
}

// Whether a line of the table is set by the store, and may be absent from JSON.
enum Flags : unsigned { kNone = 0, kSetByStore = 1, kOptionalInJson = 2 };

// The line of the table for `Member`, named `name`.
template <auto Member>
EpisodeField field(const char* name, unsigned flags = kNone) {
  using T = typename MemberTraits<decltype(Member)>::Type;
  constexpr FieldKind kind = kind_of<T>();
  const auto get = [](const Episode& e) -> FieldValue {
    const T& v = member<Member>(e);
    if constexpr (kind == FieldKind::kInteger) {
      return FieldValue(std::in_place_type<int64_t>, v);
    } else {
      return FieldValue(std::in_place_type<T>, v);
    }
  };
  const auto set = [](Episode& e, const FieldValue& v) {
    if constexpr (kind == FieldKind::kInteger) {
      member<Member>(e) = static_cast<T>(std::get<int64_t>(v));
    } else {
      member<Member>(e) = std::get<T>(v);
    }
  };
  return EpisodeField{name, kind, (flags & kSetByStore) != 0, (flags & (kOptionalInJson | kSetByStore)) != 0, get, set};
}

using R = sim::EpisodeResult;

}  // namespace

const std::array<EpisodeField, 16> kEpisodeFields = {{
    field<&Episode::run_id>("run_id"),
    field<&Episode::episode>("episode"),
    field<&Episode::seed>("seed"),
    field<&R::coverage>("coverage"),
    field<&R::instant_coverage_mean>("instant_coverage_mean"),
    field<&R::discounted_reward>("discounted_reward"),
    field<&R::total_reward>("total_reward"),
    field<&R::total_reward_db_sum>("total_reward_db_sum"),
    field<&R::efficiency>("efficiency"),
    field<&R::transmitted>("transmitted"),
    field<&R::decoded>("decoded"),
    field<&R::detected>("detected"),
    field<&R::lost>("lost"),
    field<&R::steps>("steps"),
    // Added by migration 1 -> 2: JSON written before lacks it.
    field<&Episode::missed_actions>("missed_actions", kOptionalInJson),
    // The store's time of the write.
    field<&Episode::finished_at>("finished_at", kSetByStore),
}};

FieldValue zero_value(FieldKind kind) {
  switch (kind) {
    case FieldKind::kU64Text:
      return FieldValue(std::in_place_type<uint64_t>, 0);
    case FieldKind::kInteger:
      return FieldValue(std::in_place_type<int64_t>, 0);
    case FieldKind::kReal:
      return FieldValue(std::in_place_type<double>, 0.0);
    case FieldKind::kText:
      break;
  }
  return FieldValue(std::in_place_type<std::string>);
}

}  // namespace isac::store

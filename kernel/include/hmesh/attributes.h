#pragma once
/// Typed, named per-element attributes that live inside a Manifold: they grow
/// as elements are added and are remapped by Manifold::cleanup().
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <typeindex>
#include <utility>
#include <vector>

#include "hmesh/errors.h"
#include "hmesh/ids.h"

namespace hmesh {

namespace detail {

/// Type-erased storage of one attribute array.
class AttributeArrayBase {
 public:
  virtual ~AttributeArrayBase() = default;
  virtual std::type_index type() const = 0;
  virtual std::size_t size() const = 0;
  /// Grow or shrink to n elements (new elements take the default value).
  virtual void resize(std::size_t n) = 0;
  /// Keep elements in the order given by new_to_old (new index -> old index).
  virtual void gather(const std::vector<std::uint32_t>& new_to_old) = 0;
  /// Append a copy of other's elements (same type), as in Manifold::merge_with.
  virtual void append(const AttributeArrayBase& other) = 0;
  /// Copy element `from` to element `to` (e.g. a vertex split off a bow-tie).
  virtual void copy_element(std::size_t from, std::size_t to) = 0;
  virtual std::unique_ptr<AttributeArrayBase> clone() const = 0;
};

template <class T>
class AttributeArray final : public AttributeArrayBase {
  static_assert(!std::is_same_v<T, bool>,
                "use std::uint8_t for flags: std::vector<bool> is bit-packed and not "
                "safe for parallel writes");

 public:
  explicit AttributeArray(T init) : init_(std::move(init)) {}
  std::type_index type() const override { return typeid(T); }
  std::size_t size() const override { return data_.size(); }
  void resize(std::size_t n) override { data_.resize(n, init_); }
  void gather(const std::vector<std::uint32_t>& new_to_old) override {
    std::vector<T> out;
    out.reserve(new_to_old.size());
    for (std::uint32_t o : new_to_old) out.push_back(data_[o]);
    data_.swap(out);
  }
  void append(const AttributeArrayBase& other) override {
    const auto& o = static_cast<const AttributeArray&>(other);
    data_.insert(data_.end(), o.data_.begin(), o.data_.end());
  }
  void copy_element(std::size_t from, std::size_t to) override { data_[to] = data_[from]; }
  std::unique_ptr<AttributeArrayBase> clone() const override {
    return std::make_unique<AttributeArray>(*this);
  }
  std::vector<T>& data() { return data_; }
  const std::vector<T>& data() const { return data_; }
  const T& init() const { return init_; }

 private:
  T init_;
  std::vector<T> data_;
};

/// All attributes of one element kind, looked up by name.
class AttributeSet {
 public:
  AttributeSet() = default;
  AttributeSet(const AttributeSet& o) { copy_from(o); }
  AttributeSet& operator=(const AttributeSet& o) {
    if (this != &o) {
      items_.clear();
      copy_from(o);
    }
    return *this;
  }
  AttributeSet(AttributeSet&&) noexcept = default;
  AttributeSet& operator=(AttributeSet&&) noexcept = default;

  template <class T>
  AttributeArray<T>* add(std::string name, T init, std::size_t n) {
    if (find(name)) throw InvalidArgument("attribute '" + name + "' exists already");
    auto a = std::make_unique<AttributeArray<T>>(std::move(init));
    a->resize(n);
    auto* p = a.get();
    items_.emplace_back(std::move(name), std::move(a));
    return p;
  }
  template <class T>
  AttributeArray<T>* get(std::string_view name) const {
    AttributeArrayBase* b = find(name);
    if (!b) return nullptr;
    if (b->type() != typeid(T))
      throw InvalidArgument("attribute '" + std::string(name) + "' has another type");
    return static_cast<AttributeArray<T>*>(b);
  }
  AttributeArrayBase* find(std::string_view name) const {
    for (auto& [n, a] : items_)
      if (n == name) return a.get();
    return nullptr;
  }
  bool remove(std::string_view name) {
    for (auto it = items_.begin(); it != items_.end(); ++it)
      if (it->first == name) {
        items_.erase(it);
        return true;
      }
    return false;
  }
  std::vector<std::string> names() const {
    std::vector<std::string> r;
    for (auto& [n, a] : items_) r.push_back(n);
    return r;
  }
  bool empty() const { return items_.empty(); }
  void resize(std::size_t n) {
    for (auto& [nm, a] : items_) a->resize(n);
  }
  void gather(const std::vector<std::uint32_t>& new_to_old) {
    for (auto& [nm, a] : items_) a->gather(new_to_old);
  }
  void copy_element(std::size_t from, std::size_t to) {
    for (auto& [nm, a] : items_) a->copy_element(from, to);
  }
  /// Append other's arrays whose name and type match ours; others get defaults.
  void append(const AttributeSet& other, std::size_t old_n, std::size_t other_n) {
    for (auto& [nm, a] : items_) {
      AttributeArrayBase* b = other.find(nm);
      if (b && b->type() == a->type() && b->size() == other_n) {
        a->append(*b);
      } else {
        a->resize(old_n + other_n);
      }
    }
  }

 private:
  void copy_from(const AttributeSet& o) {
    for (auto& [n, a] : o.items_) items_.emplace_back(n, a->clone());
  }
  std::vector<std::pair<std::string, std::unique_ptr<AttributeArrayBase>>> items_;
};

}  // namespace detail

/// A handle to one attribute array. It stays valid while the attribute exists
/// in the mesh (growth and cleanup() keep it valid); indexing past the end is
/// an assertion, never a silent resize.
template <class T, class IdT>
class Attribute {
 public:
  Attribute() = default;
  explicit Attribute(detail::AttributeArray<T>* a) : a_(a) {}
  T& operator[](IdT id) {
    HMESH_ASSERT(a_ && id.index() < a_->data().size());
    return a_->data()[id.index()];
  }
  const T& operator[](IdT id) const {
    HMESH_ASSERT(a_ && id.index() < a_->data().size());
    return a_->data()[id.index()];
  }
  std::size_t size() const { return a_ ? a_->data().size() : 0; }
  T* data() { return a_->data().data(); }
  const T* data() const { return a_->data().data(); }
  explicit operator bool() const { return a_ != nullptr; }

 private:
  detail::AttributeArray<T>* a_ = nullptr;
};

template <class T> using VertexAttribute = Attribute<T, VertexID>;
template <class T> using FaceAttribute = Attribute<T, FaceID>;
template <class T> using HalfEdgeAttribute = Attribute<T, HalfEdgeID>;
template <class T> using EdgeAttribute = Attribute<T, EdgeID>;

}  // namespace hmesh

// Freeing a container's memory before it goes out of scope, where a stage is done with a large
// array and the next one allocates. (`v = {}` does not do it: it picks the initializer_list
// assignment, which empties v and keeps its capacity.)
#pragma once

namespace uvp {
namespace detail {

template <class Container>
void release(Container& c) {
  Container().swap(c);
}

}  // namespace detail
}  // namespace uvp

#pragma once
// An example reconstruction method that lives outside the library and is
// registered by name, as a user's own method would be.

namespace blend::examples {

/// Registers "laplacian-coords" (plain Laplacian coordinates) with
/// blend::register_reconstruction_method. Idempotent: a second call replaces
/// the factory with an identical one.
void register_laplacian_coords_method();

}  // namespace blend::examples

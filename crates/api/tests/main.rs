//! cspm-api's integration tests, in one test binary (`cargo test -p cspm-api --test
//! api`): the router without a socket, a module per concern.

mod fuzz;
mod router;

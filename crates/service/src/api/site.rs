//! The site a request addresses, as handlers take it ([`Site`]): put into the
//! request by the site-prefix layer ([`super::sites::address`]) or, for the
//! unprefixed routes, the default site.

use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::http::request::Parts;

use super::error::ApiError;
use crate::state::Hub;

/// The site a request addresses (`/api/v1/sites/{site}/…`, else the default site).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Site(pub String);

impl Site {
    pub fn id(&self) -> &str {
        &self.0
    }
}

impl FromRequestParts<Arc<Hub>> for Site {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut Parts,
        hub: &Arc<Hub>,
    ) -> Result<Self, Self::Rejection> {
        Ok(parts
            .extensions
            .get::<Site>()
            .cloned()
            .unwrap_or_else(|| Site(hub.sites.default_site().id().to_string())))
    }
}

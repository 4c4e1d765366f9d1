//! Optimistic concurrency on the layout (issue 31): every version's `ETag` is
//! `"v<version>"`; an edit's `If-Match` names the version it was made on and
//! is answered 412, with the current version, when another came since.
//! Without `If-Match` an edit applies to the newest layout at commit time.

use axum::http::{header, HeaderMap, StatusCode};

use super::error::{ApiError, ApiResult};
use scan2twin_store::VersionInfo;

/// The versions an `If-Match` header accepts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IfMatch {
    /// No header, or `*`: whatever is newest.
    Any,
    /// One of these versions, or 412.
    Versions(Vec<i64>),
}

impl IfMatch {
    /// The request's `If-Match` (`"v12"`, `W/"v12"`, `"12"`, a list, or `*`).
    pub fn of(headers: &HeaderMap) -> ApiResult<IfMatch> {
        let Some(raw) = headers.get(header::IF_MATCH) else {
            return Ok(IfMatch::Any);
        };
        let text = raw
            .to_str()
            .map_err(|_| ApiError::bad_request("If-Match: not text"))?;
        let mut versions = Vec::new();
        for tag in text.split(',').map(str::trim).filter(|t| !t.is_empty()) {
            if tag == "*" {
                return Ok(IfMatch::Any);
            }
            let bare = tag.trim_start_matches("W/").trim_matches('"');
            let number = bare.strip_prefix('v').unwrap_or(bare);
            versions.push(number.parse::<i64>().map_err(|_| {
                ApiError::bad_request(format!(
                    "If-Match: {tag:?} is not a layout version's ETag (\"v12\", as GET /layout sends it)"
                ))
            })?);
        }
        if versions.is_empty() {
            return Err(ApiError::bad_request("If-Match: empty"));
        }
        Ok(IfMatch::Versions(versions))
    }

    /// Whether an edit of `version` may go ahead.
    pub fn accepts(&self, version: i64) -> bool {
        match self {
            IfMatch::Any => true,
            IfMatch::Versions(v) => v.contains(&version),
        }
    }

    pub fn is_any(&self) -> bool {
        *self == IfMatch::Any
    }
}

/// 412: the edit was made on another version than `current`, which the body
/// carries (`current`) and the `ETag` names, so a client can reload it.
pub fn stale(asked: &IfMatch, current: &VersionInfo) -> ApiError {
    let made_on = match asked {
        IfMatch::Versions(v) => v
            .iter()
            .map(|v| format!("v{v}"))
            .collect::<Vec<_>>()
            .join(", "),
        IfMatch::Any => "an older version".into(),
    };
    ApiError::new(
        StatusCode::PRECONDITION_FAILED,
        format!(
            "the layout changed while you were editing: the edit was made on {made_on}, the layout is now v{}; reload it and edit again",
            current.version
        ),
    )
    .with_field(
        "current",
        serde_json::to_value(current).unwrap_or_default(),
    )
    .with_header(header::ETAG, &current.etag())
}

/// 409 with `Retry-After`: the twin is busy for a moment (its library is
/// being refreshed); nothing was changed.
pub fn busy(what: &str, retry_after_secs: u64) -> ApiError {
    ApiError::new(
        StatusCode::CONFLICT,
        format!("{what}: the model bank is being rebuilt; nothing was changed, try again in {retry_after_secs} s"),
    )
    .with_header(header::RETRY_AFTER, &retry_after_secs.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(value: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(
            header::IF_MATCH,
            value.parse().unwrap_or_else(|e| panic!("{e}")),
        );
        h
    }

    #[test]
    fn if_match_reads_etags_lists_and_star() {
        assert_eq!(IfMatch::of(&HeaderMap::new()).ok(), Some(IfMatch::Any));
        assert_eq!(IfMatch::of(&with("*")).ok(), Some(IfMatch::Any));
        assert_eq!(
            IfMatch::of(&with("\"v12\"")).ok(),
            Some(IfMatch::Versions(vec![12]))
        );
        assert_eq!(
            IfMatch::of(&with("W/\"v3\", \"4\"")).ok(),
            Some(IfMatch::Versions(vec![3, 4]))
        );
        assert!(IfMatch::of(&with("\"abc\"")).is_err());
        assert!(IfMatch::Versions(vec![3]).accepts(3) && !IfMatch::Versions(vec![3]).accepts(4));
    }
}

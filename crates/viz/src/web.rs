//! The Rerun web viewer of the pinned SDK, file by file, for the daemon's
//! `/viewer`: its page, JS and Wasm come bundled in the `re_web_viewer_server`
//! crate (included at build time), so nothing is downloaded at build or run
//! time. Built without the `rerun` feature there is none ([`NoViewer::NotBuilt`]).

/// One file of the viewer.
#[derive(Debug, Clone, Copy)]
pub struct Asset {
    pub mime: &'static str,
    pub bytes: &'static [u8],
}

/// Why a file of the viewer cannot be had.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NoViewer {
    #[error("this scan2twin was built without the Rerun web viewer (cargo feature `rerun`); rebuild it with default features to use /viewer")]
    NotBuilt,
    #[error("the web viewer has no file {0:?}")]
    NoFile(String),
    #[error("the web viewer bundled in this build cannot be loaded: {0}")]
    Load(String),
}

/// The viewer's file `name` (`index.html`, `re_viewer.js`, `re_viewer_bg.wasm`, …).
pub fn asset(name: &str) -> Result<Asset, NoViewer> {
    #[cfg(feature = "rerun")]
    {
        bundled::asset(name)
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = name;
        Err(NoViewer::NotBuilt)
    }
}

#[cfg(feature = "rerun")]
mod bundled {
    use std::sync::OnceLock;

    use re_web_viewer_server::WebViewerData;

    use super::{Asset, NoViewer};

    /// The bundled files, loaded once (they are `'static` data of the binary).
    fn data() -> Result<&'static WebViewerData, NoViewer> {
        static DATA: OnceLock<Result<WebViewerData, String>> = OnceLock::new();
        DATA.get_or_init(|| WebViewerData::load(None).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| NoViewer::Load(e.clone()))
    }

    pub fn asset(name: &str) -> Result<Asset, NoViewer> {
        let d = data()?;
        let (mime, bytes): (&'static str, &'static [u8]) = match name {
            "index.html" => ("text/html; charset=utf-8", d.index_html()),
            "re_viewer.js" => ("text/javascript", d.viewer_js()),
            "re_viewer_bg.wasm" => ("application/wasm", d.viewer_wasm()),
            "favicon.ico" => ("image/x-icon", d.favicon()),
            "apple-touch-icon.png" => ("image/png", d.apple_touch_icon()),
            "sw.js" => ("text/javascript", d.sw_js()),
            "signed-in" => ("text/html; charset=utf-8", d.signed_in_html()),
            "signed-out" => ("text/html; charset=utf-8", d.signed_out_html()),
            other => return Err(NoViewer::NoFile(other.to_string())),
        };
        Ok(Asset { mime, bytes })
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn the_bundled_viewer_has_its_page_script_and_wasm() {
            let page = asset("index.html").unwrap();
            assert!(String::from_utf8_lossy(page.bytes).contains("re_viewer.js"));
            let wasm = asset("re_viewer_bg.wasm").unwrap();
            assert_eq!(&wasm.bytes[..4], b"\0asm");
            assert_eq!(wasm.mime, "application/wasm");
            assert!(matches!(asset("../Cargo.toml"), Err(NoViewer::NoFile(_))));
        }
    }
}

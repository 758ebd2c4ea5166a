// Hash routing ("#/compare?sort=armse"): every view is a shareable URL and the API server needs
// no fallback rules for client routes.
import { useCallback, useEffect, useState } from "react";

export interface Route {
  page: string;
  params: URLSearchParams;
}

export function parseHash(hash: string): Route {
  const h = hash.replace(/^#\/?/, "");
  const [path, query = ""] = h.split("?", 2);
  return { page: path.split("/")[0] || "tune", params: new URLSearchParams(query) };
}

export function formatHash(page: string, params?: Record<string, string | number | undefined | null>): string {
  const qs = new URLSearchParams();
  for (const [k, v] of Object.entries(params ?? {})) {
    if (v !== undefined && v !== null && v !== "") qs.set(k, String(v));
  }
  const q = qs.toString();
  return `#/${page}${q ? `?${q}` : ""}`;
}

export function useRoute(): Route {
  const [route, setRoute] = useState(() => parseHash(window.location.hash));
  useEffect(() => {
    const on = () => setRoute(parseHash(window.location.hash));
    window.addEventListener("hashchange", on);
    return () => window.removeEventListener("hashchange", on);
  }, []);
  return route;
}

/** Replace the current view's query (no new history entry): the URL always describes the view. */
export function useQueryState(page: string): [URLSearchParams, (p: Record<string, string | number | undefined | null>) => void] {
  const route = useRoute();
  const set = useCallback(
    (p: Record<string, string | number | undefined | null>) => {
      const merged: Record<string, string | null | undefined | number> = Object.fromEntries(route.params);
      Object.assign(merged, p);
      const next = formatHash(page, merged);
      if (next !== window.location.hash) window.history.replaceState(null, "", next);
      window.dispatchEvent(new HashChangeEvent("hashchange"));
    },
    [page, route.params],
  );
  return [route.params, set];
}

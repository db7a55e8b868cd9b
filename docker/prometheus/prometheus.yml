# Prometheus scraping ferretd (docker/compose.yaml's "prometheus" service). For a ferretd with
# tokens, scrapes authenticate as an operator:
#     basic_auth: {username: alice, password_file: /run/secrets/ferret-operator-token}
global:
  scrape_interval: 15s
  evaluation_interval: 15s
scrape_configs:
  - job_name: ferretd
    static_configs:
      - targets: ["ferretd:9464"]
